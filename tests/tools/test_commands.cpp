// Every command's setup() (parse and validate, no I/O) and --help, called in the process: the
// contract of tools/command.hpp. The paths given do not exist, so a setup() that touched a file
// would fail here.

#include "core/error.hpp"
#include "tools/command.hpp"

#include <gtest/gtest.h>

#include <map>
#include <string>
#include <vector>

using namespace bdisp;
using namespace bdisp::tools;

namespace {

const std::string nowhere = "/nonexistent-bdisp-test";

// A minimal valid command line of each command (files that do not exist: setup() must not look).
const std::map<std::string, std::vector<std::string>>& minimal_arguments() {
    static const std::map<std::string, std::vector<std::string>> m{
        {"synth", {"--out", nowhere + "/archive"}},
        {"ingest", {nowhere + "/a.grib", "--db", nowhere + "/c.db", "--site", "S", "--lat", "39.93", "--lon", "9.7"}},
        {"profiles", {"--db", nowhere + "/c.db", "--site", "S"}},
        {"sources", {"--db", nowhere + "/c.db", "--site", "S"}},
        {"stats", {"--db", nowhere + "/c.db", "--site", "S"}},
        {"query", {"--db", nowhere + "/c.db"}},
        {"plot", {"acf", "--out", nowhere + "/acf.png", "--db", nowhere + "/c.db", "--site", "S", "--lead", "12"}},
        {"predict", {"--balloon", nowhere + "/b.json", "--launch", "2007-02-24T10:00Z", "--out", nowhere + "/t.csv"}},
        {"disperse",
         {"--balloon", nowhere + "/b.json", "--launch", "2007-02-24T10:00Z", "--lead", "12", "--db", nowhere + "/c.db",
          "--site", "S", "--out", nowhere + "/d"}},
        {"montecarlo",
         {"--balloon", nowhere + "/b.json", "--launch", "2007-02-24T10:00Z", "--lead", "12", "--db", nowhere + "/c.db",
          "--site", "S", "--out", nowhere + "/m"}},
        {"verify",
         {"--db", nowhere + "/c.db", "--site", "S", "--lead", "12", "--balloon", nowhere + "/b.json", "--out",
          nowhere + "/v"}},
        {"report", {"--disperse", nowhere + "/d", "--out", nowhere + "/r.html"}},
        {"window",
         {"--forecast", nowhere + "/f.grib", "--balloon", nowhere + "/b.json", "--from", "2007-02-24T06:00Z", "--to",
          "2007-02-24T18:00Z", "--drop-altitude-m", "30000", "--db", nowhere + "/c.db", "--site", "S", "--out",
          nowhere + "/w"}},
        {"demo", {"--out", nowhere + "/demo"}},
        {"check", {"--db", nowhere + "/c.db"}},
    };
    return m;
}

std::string usage_error(Command& c, const std::vector<std::string>& args) {
    try {
        c.setup(args);
    } catch (const UsageError& e) {
        return e.what();
    }
    return {};
}

}  // namespace

TEST(Commands, EveryCommandHasAMinimalCommandLineInThisTest) {
    for (const auto& c : make_commands())
        EXPECT_TRUE(minimal_arguments().count(c->name())) << "no minimal command line for bdisp " << c->name();
}

TEST(Commands, EveryCommandParsesItsMinimalCommandLineWithoutTouchingAFile) {
    for (const auto& c : make_commands()) {
        const auto it = minimal_arguments().find(c->name());
        if (it == minimal_arguments().end()) continue;
        try {
            EXPECT_TRUE(c->setup(it->second)) << c->name();
        } catch (const Error& e) {
            ADD_FAILURE() << "bdisp " << c->name() << ": " << e.what();
        }
    }
}

TEST(Commands, HelpIsAskedForNotAnErrorAndShowsUsageAndExitStatus) {
    for (const auto& c : make_commands()) {
        EXPECT_FALSE(c->setup({"--help"})) << c->name();
        const std::string h = c->help();
        EXPECT_NE(h.find("bdisp " + c->name()), std::string::npos) << h;
        EXPECT_NE(h.find("EXIT STATUS"), std::string::npos) << c->name();
        EXPECT_EQ(h.find("/work/"), std::string::npos) << c->name() << " shows a build path in its help";
    }
}

TEST(Commands, AnUnknownFlagIsAUsageErrorNamingIt) {
    for (const auto& c : make_commands()) {
        std::vector<std::string> args =
            minimal_arguments().count(c->name()) ? minimal_arguments().at(c->name()) : std::vector<std::string>{};
        args.push_back("--no-such-flag");
        const std::string m = usage_error(*c, args);
        EXPECT_NE(m.find("--no-such-flag"), std::string::npos) << c->name() << ": '" << m << "'";
    }
}

TEST(Commands, ANonNumberIsCalledSoAndAnOutOfRangeValueNamesItsRange) {
    for (const auto& c : make_commands()) {
        if (c->name() != "ingest") continue;
        std::vector<std::string> args = minimal_arguments().at("ingest");
        args[6] = "abc";  // --lat abc
        std::string m = usage_error(*c, args);
        EXPECT_NE(m.find("--lat"), std::string::npos) << m;
        EXPECT_NE(m.find("'abc' is not a number"), std::string::npos) << m;
    }
    for (const auto& c : make_commands()) {
        if (c->name() != "ingest") continue;
        std::vector<std::string> args = minimal_arguments().at("ingest");
        args[6] = "95";
        const std::string m = usage_error(*c, args);
        EXPECT_NE(m.find("95 is outside [-90, 90]"), std::string::npos) << m;
    }
}

TEST(Commands, EveryRequiredOptionMissingIsAUsageErrorNamingIt) {
    // Leave out each flag of the minimal command line that help calls REQUIRED.
    for (const auto& c : make_commands()) {
        const auto it = minimal_arguments().find(c->name());
        if (it == minimal_arguments().end()) continue;
        const std::string h = c->help();
        const auto& args = it->second;
        for (std::size_t i = 0; i + 1 < args.size(); ++i) {
            if (args[i].rfind("--", 0) != 0) continue;
            const auto at = h.find("  " + args[i] + " ");
            if (at == std::string::npos) continue;
            const auto eol = h.find('\n', at);
            if (h.substr(at, eol - at).find("REQUIRED") == std::string::npos) continue;
            std::vector<std::string> fewer(args.begin(), args.begin() + static_cast<long>(i));
            fewer.insert(fewer.end(), args.begin() + static_cast<long>(i) + 2, args.end());
            auto fresh = make_commands();
            for (auto& f : fresh)
                if (f->name() == c->name()) {
                    const std::string m = usage_error(*f, fewer);
                    EXPECT_NE(m.find(args[i]), std::string::npos)
                        << c->name() << " without " << args[i] << ": '" << m << "'";
                }
        }
    }
}
