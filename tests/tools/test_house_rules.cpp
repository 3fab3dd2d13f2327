// The house rules of the command line that the sources themselves must keep (docs/cli.md): the
// libraries speak of data, never of flags; only tools/ knows flag names and turns a bad value into a
// usage error (exit 2). Read from the source tree, so that a new message that breaks the rule fails
// here rather than in a user's terminal.

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <map>
#include <regex>
#include <string>
#include <vector>

namespace fs = std::filesystem;

namespace {

struct Hit {
    std::string where;
    std::string line;
};

// Every line of the libraries' sources outside comments that matches `pattern`.
std::vector<Hit> library_lines_matching(const std::regex& pattern) {
    std::vector<Hit> hits;
    for (const char* folder : {"core", "ingest", "forecast", "db", "pipeline", "stats", "model", "synth", "report"}) {
        const fs::path dir = fs::path(BDISP_SOURCE_DIR) / folder;
        EXPECT_TRUE(fs::is_directory(dir)) << dir;
        if (!fs::is_directory(dir)) continue;
        for (const auto& entry : fs::recursive_directory_iterator(dir)) {
            const std::string ext = entry.path().extension().string();
            if (ext != ".cpp" && ext != ".hpp") continue;
            if (entry.path().filename() == "error.hpp" && entry.path().parent_path().filename() == "core") continue;
            std::ifstream in(entry.path());
            std::string line;
            for (int n = 1; std::getline(in, line); ++n) {
                const auto first = line.find_first_not_of(" \t");
                if (first == std::string::npos || line.compare(first, 2, "//") == 0 || line.compare(first, 1, "*") == 0)
                    continue;
                if (std::regex_search(line, pattern))
                    hits.push_back(
                        {fs::relative(entry.path(), BDISP_SOURCE_DIR).string() + ":" + std::to_string(n), line});
            }
        }
    }
    return hits;
}

}  // namespace

TEST(HouseRules, NoLibraryThrowsAUsageError) {
    for (const auto& h : library_lines_matching(std::regex(R"(UsageError\s*\()")))
        ADD_FAILURE() << h.where << " throws a usage error outside tools/: " << h.line;
}

TEST(HouseRules, NoLibraryMessageNamesAFlag) {
    // A string literal holding "--name": the library would be telling the user which flag to give.
    for (const auto& h : library_lines_matching(std::regex(R"re("[^"]*--[a-z][a-z0-9-]*)re")))
        ADD_FAILURE() << h.where << " names a flag outside tools/: " << h.line;
}

TEST(HouseRules, TheRulesFindWhatTheyLookFor) {
    // The same patterns on lines that break the rules: a rule that cannot fail proves nothing.
    EXPECT_TRUE(std::regex_search(R"(    throw UsageError("x");)", std::regex(R"(UsageError\s*\()")));
    EXPECT_TRUE(std::regex_search(R"(  throw DataError("use --force to overwrite");)",
                                  std::regex(R"re("[^"]*--[a-z][a-z0-9-]*)re")));
    EXPECT_FALSE(std::regex_search(R"(  throw DataError("a - b --");)", std::regex(R"re("[^"]*--[a-z][a-z0-9-]*)re")));
}

TEST(HouseRules, NoSourceOrDocumentPointsAtATrackerIssueByNumber) {
    // The tracker is outside the repository: a comment or a page says what it means instead
    // ("docs/ingest.md, The byte floor"), so that a reader of the repository alone can follow it.
    const std::regex issue(R"([Ii]ssues? #?[0-9]+)");
    const fs::path root = BDISP_SOURCE_DIR;
    std::vector<fs::path> files = {root / "README.md"};
    for (const char* folder : {"core", "ingest", "forecast", "db", "pipeline", "stats", "model", "synth", "report",
                               "tools", "tests", "bench", "samples", "docs"})
        for (const auto& entry : fs::recursive_directory_iterator(root / folder)) {
            const std::string ext = entry.path().extension().string();
            if (ext == ".cpp" || ext == ".hpp" || ext == ".md" || ext == ".py" || ext == ".sh" ||
                entry.path().filename() == "CMakeLists.txt")
                files.push_back(entry.path());
        }
    int read = 0;
    for (const auto& f : files) {
        if (f.filename() == "test_house_rules.cpp") continue;  // holds the pattern itself
        std::ifstream in(f);
        std::string line;
        for (int n = 1; std::getline(in, line); ++n)
            if (std::regex_search(line, issue))
                ADD_FAILURE() << fs::relative(f, root).string() << ":" << n << " points at a tracker issue: " << line;
        ++read;
    }
    EXPECT_GT(read, 200);
    EXPECT_TRUE(std::regex_search("see issue 14", issue));
}

TEST(HouseRules, AnErrorOfACommandDoesNotRepeatItsPrefix) {
    // main() prefixes every error with "bdisp COMMAND: "; a message that starts so itself is said twice.
    const std::regex prefixed(R"re(Error\(\s*"bdisp [a-z]+:)re");
    EXPECT_TRUE(std::regex_search(R"(throw DataError("bdisp window: no launch");)", prefixed));
    for (const auto& entry : fs::recursive_directory_iterator(fs::path(BDISP_SOURCE_DIR) / "tools")) {
        if (entry.path().extension() != ".cpp" && entry.path().extension() != ".hpp") continue;
        std::ifstream in(entry.path());
        std::string line;
        for (int n = 1; std::getline(in, line); ++n)
            if (std::regex_search(line, prefixed))
                ADD_FAILURE() << fs::relative(entry.path(), BDISP_SOURCE_DIR).string() << ":" << n << ": " << line;
    }
}

TEST(HouseRules, NoTwoHeadersDefineTheSameTypeInOneNamespace) {
    // Two different definitions of one class in a program break the one-definition rule even where no
    // file includes both; the second is a type of its own with its own name, or the first one reused.
    const std::regex ns(R"(^namespace ([A-Za-z_:]+) \{)"), type(R"(^(struct|class|enum class) ([A-Za-z_]\w*)[^;]*$)");
    EXPECT_TRUE(std::regex_search("struct ProbabilityEstimate {", type));
    EXPECT_FALSE(std::regex_search("struct TargetArea;  // model/target_area.hpp", type));
    std::map<std::string, std::string> defined;  // namespace::name -> header
    for (const char* folder :
         {"core", "ingest", "forecast", "db", "pipeline", "stats", "model", "synth", "report", "tools"})
        for (const auto& entry : fs::recursive_directory_iterator(fs::path(BDISP_SOURCE_DIR) / folder)) {
            if (entry.path().extension() != ".hpp") continue;
            std::ifstream in(entry.path());
            std::string line, current;
            std::smatch m;
            while (std::getline(in, line)) {
                if (std::regex_search(line, m, ns)) current = m[1];
                if (!std::regex_search(line, m, type)) continue;
                const std::string key = current + "::" + m[2].str();
                const std::string where = fs::relative(entry.path(), BDISP_SOURCE_DIR).string();
                const auto [it, fresh] = defined.emplace(key, where);
                if (!fresh && it->second != where)
                    ADD_FAILURE() << key << " is defined in " << it->second << " and " << where;
            }
        }
    EXPECT_GT(defined.size(), 50u);
}
