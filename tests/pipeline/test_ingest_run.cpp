// The worker-thread ingest (pipeline::ingest_files) with a decoder written here: files are real
// (their bytes are hashed), their "decoding" is a table. Several threads, a decoder that sleeps at
// random, failures in between: the catalog content must be the same for 1, 2 and 4 threads.

#include "core/error.hpp"
#include "db/catalog.hpp"
#include "pipeline/ingest_run.hpp"
#include "tests/db/catalog_test_data.hpp"
#include "tests/db/temp_dir.hpp"

#include <gtest/gtest.h>

#include <fmt/core.h>

#include <chrono>
#include <fstream>
#include <map>
#include <set>
#include <thread>

using namespace bdisp;
using namespace bdisp::db;
using namespace bdisp::pipeline;
using namespace bdisp::test;

namespace {

struct FakeArchive {
    TempDir dir;
    std::vector<std::filesystem::path> files;
    std::map<std::string, std::vector<FieldValue>> values;  // by path
    std::set<std::string> bad;                              // decoding throws

    explicit FakeArchive(int n_files) {
        for (int i = 0; i < n_files; ++i) {
            const auto path = dir / fmt::format("f{:03}.grib", i);
            std::ofstream(path) << "file " << i;
            files.push_back(path);
            // Split archive: file 2k has t, u, v of key k; file 2k+1 its z. Every 7th file fails.
            const ProfileKey k = an_key(t0 + (i / 2) * 21600);
            values[path.string()] =
                values_for(k, i % 2 == 0 ? std::vector<std::string>{"t", "u", "v"} : std::vector<std::string>{"z"});
            if (i % 7 == 3) bad.insert(path.string());
        }
    }
    FileDecoder decoder() const {
        return [this](const std::filesystem::path& p) {
            // Finish in a scrambled order: sleep 0..2 ms by a hash of the name.
            std::this_thread::sleep_for(std::chrono::microseconds(std::hash<std::string>{}(p.string()) % 2000));
            if (bad.count(p.string())) throw DataError(p.string() + ": not GRIB (test)");
            return decoded(values.at(p.string()));
        };
    }
};

std::string ingest_fake(const FakeArchive& a, int n_threads, IngestSummary* out = nullptr) {
    TempDir dir;
    Catalog cat(dir / "cat.sqlite", OpenMode::create);
    const Site site = cat.ensure_site("arbatax", 39.9, 9.7);
    std::vector<std::filesystem::path> files(a.files.rbegin(), a.files.rend());  // any order in
    std::vector<std::string> errors;
    const IngestSummary sum = ingest_files(cat, site, files, a.decoder(), test_assembler, {n_threads, "interp=test"},
                                           std::nullopt, nullptr, [&](const std::string& e) { errors.push_back(e); });
    EXPECT_EQ(static_cast<long>(errors.size()), sum.n_failed);
    if (out) *out = sum;
    std::string content = dump(cat);
    // Paths differ per temporary folder: keep the file names only.
    for (std::size_t pos; (pos = content.find(a.dir.path().string())) != std::string::npos;)
        content.erase(pos, a.dir.path().string().size());
    return content;
}

}  // namespace

TEST(IngestFiles, ContentIsTheSameForAnyThreadCountAndDecodeOrder) {
    FakeArchive a(40);
    IngestSummary sum;
    const std::string one = ingest_fake(a, 1, &sum);
    EXPECT_EQ(sum.n_files, 40);
    EXPECT_EQ(sum.n_failed, 6);  // files 3, 10, 17, 24, 31, 38
    EXPECT_EQ(sum.n_ok, 34);
    // Keys 1, 5, 8, 12, 15, 19 lost one half to a failed file: incomplete; the other 14 complete.
    EXPECT_EQ(sum.n_profiles_stored, 14);
    EXPECT_EQ(sum.n_incomplete, 6);
    EXPECT_EQ(ingest_fake(a, 2), one);
    EXPECT_EQ(ingest_fake(a, 4), one);
}

TEST(IngestFiles, UnchangedFilesAreSkippedAndChangedOnesReingested) {
    FakeArchive a(6);
    TempDir dir;
    Catalog cat(dir / "cat.sqlite", OpenMode::create);
    const Site site = cat.ensure_site("arbatax", 39.9, 9.7);
    auto run = [&](const std::string& options) {
        return ingest_files(cat, site, a.files, a.decoder(), test_assembler, {2, options}, std::nullopt, nullptr,
                            nullptr);
    };
    auto s = run("interp=test");
    EXPECT_EQ(s.n_ok, 6 - 1);  // file 3 fails
    const std::string before = dump(cat);
    s = run("interp=test");
    EXPECT_EQ(s.n_skipped, 5);
    EXPECT_EQ(s.n_failed, 1) << "failed files are retried";
    EXPECT_EQ(dump(cat), before);
    std::ofstream(a.files[0], std::ios::app) << " changed";
    s = run("interp=test");
    EXPECT_EQ(s.n_ok, 1);
    EXPECT_EQ(s.n_replaced, 1);
    s = run("interp=other");
    EXPECT_EQ(s.n_ok, 5) << "other decode options re-ingest every file";
    EXPECT_THROW(
        ingest_files(cat, site, a.files, a.decoder(), test_assembler, {0, "x"}, std::nullopt, nullptr, nullptr),
        DataError);
}
