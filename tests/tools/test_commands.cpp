// Every command's setup() (parse and validate, no I/O) and --help, called in the process: the
// contract of tools/command.hpp. The paths given do not exist, so a setup() that touched a file
// would fail here.

#include "core/error.hpp"
#include "tools/command.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <map>
#include <sstream>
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
        {"ingest",
         {nowhere + "/a.grib", "--db", nowhere + "/c.db", "--site", "S", "--lat-deg", "39.93", "--lon-deg", "9.7"}},
        {"profiles", {"--db", nowhere + "/c.db", "--site", "S"}},
        {"sources", {"--db", nowhere + "/c.db", "--site", "S"}},
        {"stats", {"--db", nowhere + "/c.db", "--site", "S"}},
        {"query", {"--db", nowhere + "/c.db"}},
        {"plot", {"acf", "--out", nowhere + "/acf.png", "--db", nowhere + "/c.db", "--site", "S", "--lead-h", "12"}},
        {"predict", {"--balloon", nowhere + "/b.json", "--launch", "2007-02-24T10:00Z", "--out", nowhere + "/t.csv"}},
        {"disperse",
         {"--balloon", nowhere + "/b.json", "--launch", "2007-02-24T10:00Z", "--lead-h", "12", "--db",
          nowhere + "/c.db", "--site", "S", "--out", nowhere + "/d"}},
        {"montecarlo",
         {"--balloon", nowhere + "/b.json", "--launch", "2007-02-24T10:00Z", "--lead-h", "12", "--db",
          nowhere + "/c.db", "--site", "S", "--out", nowhere + "/m"}},
        {"verify",
         {"--db", nowhere + "/c.db", "--site", "S", "--lead-h", "12", "--balloon", nowhere + "/b.json", "--out",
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
        args[6] = "abc";  // --lat-deg abc
        std::string m = usage_error(*c, args);
        EXPECT_NE(m.find("--lat-deg"), std::string::npos) << m;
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

namespace {

// The options a user sets with a value (not --help, not flags, not positionals, not the unlisted
// old names): what the help must explain.
std::vector<const CLI::Option*> value_options(const Command& c) {
    std::vector<const CLI::Option*> out;
    for (const CLI::Option* o : c.app().get_options()) {
        if (o->get_group().empty() || o->get_expected_max() == 0 || o->get_lnames().empty()) continue;
        out.push_back(o);
    }
    return out;
}

}  // namespace

TEST(Commands, HelpShowsTheDefaultOfEveryOptionThatHasOne) {
    // An option that holds a value before parsing (its default) shows it in --help ("=60" after the
    // type), or its description says what it is ("default: the latest before --launch").
    for (const auto& c : make_commands())
        for (const CLI::Option* o : value_options(*c)) {
            if (o->get_required()) continue;
            const bool shown = !o->get_default_str().empty();
            const bool said = o->get_description().find("default") != std::string::npos;
            // What the option holds before parsing, read the way CLI11 would show it.
            auto* m = const_cast<CLI::Option*>(o);
            const std::string before = m->get_default_str();
            m->capture_default_str();
            const std::string held = m->get_default_str();
            m->default_str(before);
            EXPECT_TRUE(shown || said || held.empty() || held == "[]")
                << "bdisp " << c->name() << " " << o->get_name() << " holds '" << held
                << "' before parsing, and --help shows no default";
            if (shown) {
                const std::string h = c->help();
                EXPECT_NE(h.find("=" + o->get_default_str()), std::string::npos) << c->name() << " " << o->get_name();
            }
        }
}

TEST(Commands, ARenamedFlagKeepsItsOldNameUnlistedAndBothNamesCannotBeGivenTogether) {
    int renamed = 0;
    for (const auto& c : make_commands()) {
        const auto it = minimal_arguments().find(c->name());
        ASSERT_NE(it, minimal_arguments().end());
        for (const CLI::Option* o : value_options(*c)) {
            const auto& names = o->get_lnames();
            if (names.size() < 2) continue;
            ++renamed;
            const std::string current = "--" + names[0], old = "--" + names[1];
            const std::string h = c->help();
            EXPECT_NE(h.find("  " + current), std::string::npos) << c->name() << " lists " << current;
            EXPECT_EQ(h.find(old + " "), std::string::npos) << c->name() << " lists the old name " << old;
            EXPECT_EQ(h.find(old + ","), std::string::npos) << c->name() << " lists the old name " << old;
            // The old name given in place of the current one sets the same option. Values from the
            // minimal command line where it has one; else the option's own default.
            std::vector<std::string> args = it->second;
            std::string value = o->get_default_str();
            bool replaced = false;
            for (auto& a : args)
                if (a == current) {
                    a = old;
                    replaced = true;
                }
            if (!replaced) {
                if (value.empty()) continue;
                args.push_back(old);
                args.push_back(value);
            }
            for (auto& f : make_commands()) {
                if (f->name() != c->name()) continue;
                try {
                    EXPECT_TRUE(f->setup(args)) << c->name() << " " << old;
                    EXPECT_EQ(f->app().get_option(current)->count(), 1U) << c->name() << " " << old;
                } catch (const Error& e) {
                    ADD_FAILURE() << "bdisp " << c->name() << " with " << old << ": " << e.what();
                }
            }
            if (!replaced) {
                args.push_back(current);
                args.push_back(value);
                for (auto& f : make_commands()) {
                    if (f->name() == c->name()) {
                        EXPECT_FALSE(usage_error(*f, args).empty()) << c->name() << ": " << old << " and " << current;
                    }
                }
            }
        }
    }
    EXPECT_GT(renamed, 10);
}

TEST(Commands, FlagsWithAUnitEndInIt) {
    // The house rule (docs/cli.md): a value in metres, seconds, hours or degrees has its unit at the
    // end of the flag. The words below name such quantities; a flag holding one must end in a unit.
    const std::vector<std::string> quantity_words = {"altitude", "altitudes", "lead", "leads",   "step",
                                                     "steps",    "lat",       "lon",  "timeout", "tolerance",
                                                     "lag",      "zmin",      "zmax", "dz",      "layer"};
    const std::vector<std::string> units = {"-m", "-s", "-h", "-deg", "-kg", "-hours", "-days"};
    for (const auto& c : make_commands())
        for (const CLI::Option* o : value_options(*c)) {
            const std::string name = o->get_name();
            bool quantity = false;
            std::stringstream words(name.substr(2));
            for (std::string w; std::getline(words, w, '-');)
                if (std::find(quantity_words.begin(), quantity_words.end(), w) != quantity_words.end()) quantity = true;
            if (!quantity) continue;
            bool unit = false;
            for (const auto& u : units)
                if (name.size() > u.size() && name.compare(name.size() - u.size(), u.size(), u) == 0) unit = true;
            EXPECT_TRUE(unit) << "bdisp " << c->name() << " " << name << " holds a quantity and names no unit";
        }
}
