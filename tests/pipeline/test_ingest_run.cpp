// The worker-thread ingest (pipeline::ingest_files) with a decoder written here: files are real
// (their bytes are hashed), their "decoding" is a table. Several threads, a decoder that sleeps at
// random, failures in between: the catalog content must be the same for 1, 2 and 4 threads.

#include "core/error.hpp"
#include "db/catalog.hpp"
#include "db/content_hash.hpp"
#include "pipeline/ingest_run.hpp"
#include "tests/db/catalog_test_data.hpp"
#include "tests/db/temp_dir.hpp"

#include <gtest/gtest.h>

#include <fmt/core.h>

#include <fcntl.h>
#include <sys/stat.h>

#include <chrono>
#include <condition_variable>
#include <deque>
#include <fstream>
#include <map>
#include <mutex>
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

// Paths differ per temporary folder: keep the file names only.
std::string content_without_folder(Catalog& cat, const FakeArchive& a) {
    std::string content = dump(cat);
    for (std::size_t pos; (pos = content.find(a.dir.path().string())) != std::string::npos;)
        content.erase(pos, a.dir.path().string().size());
    return content;
}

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
    return content_without_folder(cat, a);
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

namespace {

// The ranks of a distributed ingest as threads of this process: a mailbox per (from, to) and one
// per rank for the broadcast, which is what pipeline::Peers asks of MPI.
class ThreadPeers {
public:
    explicit ThreadPeers(int size) : m_size(size) {}
    class Rank final : public Peers {
    public:
        Rank(ThreadPeers& all, int rank) : m_all(all), m_rank(rank) {}
        int rank() const override { return m_rank; }
        int size() const override { return m_all.m_size; }
        void send(int to, const std::string& bytes) override { m_all.put({m_rank, to}, bytes); }
        std::string receive(int from) override { return m_all.take({from, m_rank}); }
        std::string broadcast(const std::string& bytes) override {
            if (m_rank != 0) return m_all.take({-1, m_rank});
            for (int r = 1; r < m_all.m_size; ++r) m_all.put({-1, r}, bytes);
            return bytes;
        }

    private:
        ThreadPeers& m_all;
        int m_rank;
    };

private:
    void put(std::pair<int, int> box, const std::string& bytes) {
        {
            std::lock_guard lock(m_mutex);
            m_boxes[box].push_back(bytes);
        }
        m_cv.notify_all();
    }
    std::string take(std::pair<int, int> box) {
        std::unique_lock lock(m_mutex);
        m_cv.wait(lock, [&] { return !m_boxes[box].empty(); });
        std::string b = std::move(m_boxes[box].front());
        m_boxes[box].pop_front();
        return b;
    }
    int m_size;
    std::mutex m_mutex;
    std::condition_variable m_cv;
    std::map<std::pair<int, int>, std::deque<std::string>> m_boxes;
};

std::string ingest_on_ranks(const FakeArchive& a, int n_ranks, IngestSummary& sum, Catalog& cat) {
    const Site site = cat.ensure_site("arbatax", 39.9, 9.7);
    ThreadPeers peers(n_ranks);
    std::vector<std::unique_ptr<ThreadPeers::Rank>> ranks;
    for (int r = 0; r < n_ranks; ++r) ranks.push_back(std::make_unique<ThreadPeers::Rank>(peers, r));
    const FileDecoder one = a.decoder();
    const SitesFileDecoder decode = [&](const std::filesystem::path& p) {
        return std::vector<SiteDecoded>{{one(p), {}}};
    };
    std::vector<std::jthread> others;
    for (int r = 1; r < n_ranks; ++r)
        others.emplace_back([&, r] {
            IngestOptions o{2, "interp=test", ranks[static_cast<std::size_t>(r)].get()};
            serve_decodes(a.files, 1, decode, o);
        });
    std::vector<std::string> errors;
    sum = ingest_sites(cat, {site}, a.files, decode, test_assembler, {2, "interp=test", ranks[0].get()}, std::nullopt,
                       nullptr, [&](const std::string& e) { errors.push_back(e); });
    others.clear();
    EXPECT_EQ(static_cast<long>(errors.size()), sum.n_failed);
    return content_without_folder(cat, a);
}

}  // namespace

// Files decoded on other ranks and written by rank 0 give the catalog of one process, failures
// included; a second run skips on every rank what is unchanged.
TEST(IngestFiles, RanksThatDecodeSharesGiveTheContentOfOneProcess) {
    FakeArchive a(23);
    const std::string one = ingest_fake(a, 2);
    for (int n_ranks : {2, 3}) {
        TempDir dir;
        Catalog cat(dir / "cat.sqlite", OpenMode::create);
        IngestSummary sum;
        EXPECT_EQ(ingest_on_ranks(a, n_ranks, sum, cat), one) << n_ranks << " ranks";
        EXPECT_EQ(sum.n_failed, 3);  // files 3, 10, 17
        EXPECT_EQ(ingest_on_ranks(a, n_ranks, sum, cat), one);
        EXPECT_EQ(sum.n_skipped, 20) << n_ranks << " ranks";
    }
}

// A re-run knows an unchanged file by its quick identity (size, mtime in ns, 192 KiB of its
// bytes): it does not read it whole. A large file the decoder reads at the byte floor (a few bytes
// of it: the decoder gives no content hash) is never hashed whole: its row has no content hash, a
// change of a byte outside the sample that keeps the size and restores the mtime escapes
// (docs/catalog.md, "Unchanged files"), a change with a new mtime does not, and a new mtime over
// the same bytes (a touch) decodes it again, replacing its values with the same ones.
TEST(IngestFiles, AnUnchangedFileIsKnownWithoutReadingItWhole) {
    TempDir dir;
    const auto path = dir / "big.grib";
    const std::int64_t size = 3 << 20;
    std::string bytes(static_cast<std::size_t>(size), 'x');
    std::ofstream(path, std::ios::binary) << bytes;
    Catalog cat(dir / "cat.sqlite", OpenMode::create);
    const Site site = cat.ensure_site("arbatax", 39.9, 9.7);
    long n_decodes = 0;
    const FileDecoder decode = [&](const std::filesystem::path&) {
        ++n_decodes;
        return decoded(values_for(an_key(t0), {"t", "u", "v", "z"}));
    };
    auto run = [&] {
        return ingest_files(cat, site, {path}, decode, test_assembler, {1, "interp=test"}, std::nullopt, nullptr,
                            nullptr);
    };
    EXPECT_EQ(run().n_ok, 1);
    const auto first = cat.sources(site.id).at(path.string()).file;
    EXPECT_EQ(first.quick_hash.size(), 17u);
    EXPECT_EQ(first.quick_hash[0], 'q');
    EXPECT_EQ(first.content_hash, "") << "not hashed whole: the decoder read a few bytes of it";
    EXPECT_EQ(run().n_skipped, 1);

    struct stat st {};
    ASSERT_EQ(::stat(path.c_str(), &st), 0);
    auto write_byte = [&](std::int64_t offset, char c, bool keep_mtime) {
        {
            std::fstream f(path, std::ios::in | std::ios::out | std::ios::binary);
            f.seekp(offset);
            f.put(c);
        }
        if (keep_mtime) {
            const timespec times[2] = {st.st_atim, st.st_mtim};
            ASSERT_EQ(::utimensat(AT_FDCWD, path.c_str(), times, 0), 0);
        }
    };
    // Halfway between the first 64 KiB and the first sampled block: not in the sample.
    const std::int64_t unsampled = 65536 + (size - 2 * 65536 - 4096) / 17 / 2;
    write_byte(unsampled, 'y', true);
    EXPECT_EQ(run().n_skipped, 1) << "escapes: same size, same mtime, outside the sample";
    EXPECT_EQ(n_decodes, 1);
    write_byte(unsampled, 'z', false);
    // A new mtime (the nanoseconds of this write) with new bytes: re-ingested.
    const auto again = run();
    EXPECT_EQ(again.n_ok, 1);
    EXPECT_EQ(again.n_replaced, 1);
    EXPECT_EQ(n_decodes, 2);
    EXPECT_NE(cat.sources(site.id).at(path.string()).file.quick_hash, first.quick_hash);
    // The same bytes under a new mtime (a touch): decoded again, the same values replacing themselves.
    ::stat(path.c_str(), &st);
    timespec later[2] = {st.st_atim, st.st_mtim};
    later[1].tv_sec += 100;
    ASSERT_EQ(::utimensat(AT_FDCWD, path.c_str(), later, 0), 0);
    const std::string before = dump(cat);
    const auto touched = run();
    EXPECT_EQ(touched.n_ok, 1);
    EXPECT_EQ(touched.n_replaced, 1);
    EXPECT_EQ(n_decodes, 3);
    EXPECT_EQ(dump(cat), before) << "the same values, profiles and source row (but its mtime and identity)";
    const auto refreshed = cat.sources(site.id).at(path.string()).file;
    EXPECT_EQ(refreshed.mtime, later[1].tv_sec);
    EXPECT_EQ(refreshed.content_hash, "");
    // ... and the next run knows it by its new quick identity.
    EXPECT_EQ(run().n_skipped, 1);
    EXPECT_EQ(n_decodes, 3);
}

// Where the file is read whole anyway, the content hash is kept at no further read: a file of at
// most 1 MiB from the bytes its quick identity read, a larger one from the decoder that read all
// of it (DecodedFile::content_hash, GribFile's). Such a file under a new mtime with the same bytes
// is hashed, known and not decoded again; the truth is file_content_hash (libxxhash's digests,
// test_db).
TEST(IngestFiles, AFileReadWholeKeepsItsContentHashAndATouchIsNotDecodedAgain) {
    TempDir dir;
    const auto small = dir / "small.grib";
    const auto big = dir / "big.grib";
    std::ofstream(small, std::ios::binary) << "a small file";
    std::ofstream(big, std::ios::binary) << std::string(std::size_t{3} << 20, 'c');
    Catalog cat(dir / "cat.sqlite", OpenMode::create);
    const Site site = cat.ensure_site("arbatax", 39.9, 9.7);
    // The decoder runs on the ingest's 2 threads at once: the count is kept under a lock (an
    // unguarded std::map insertion from both raced, and the test failed now and then under load).
    std::map<std::string, long> n_decodes;
    std::mutex n_decodes_lock;
    const FileDecoder decode = [&](const std::filesystem::path& p) {
        {
            const std::lock_guard<std::mutex> hold(n_decodes_lock);
            ++n_decodes[p.filename().string()];
        }
        DecodedFile d = decoded(values_for(an_key(p == small ? t0 : t0 + 21600), {"t", "u", "v", "z"}));
        if (p == big) d.content_hash = file_content_hash(p);  // a decoder that read every byte
        return d;
    };
    auto run = [&] {
        return ingest_files(cat, site, {small, big}, decode, test_assembler, {2, "interp=test"}, std::nullopt, nullptr,
                            nullptr);
    };
    EXPECT_EQ(run().n_ok, 2);
    EXPECT_EQ(cat.sources(site.id).at(small.string()).file.content_hash, file_content_hash(small));
    EXPECT_EQ(cat.sources(site.id).at(big.string()).file.content_hash, file_content_hash(big));
    for (const auto& p : {small, big}) {
        struct stat st {};
        ASSERT_EQ(::stat(p.c_str(), &st), 0);
        timespec later[2] = {st.st_atim, st.st_mtim};
        later[1].tv_sec += 100;
        ASSERT_EQ(::utimensat(AT_FDCWD, p.c_str(), later, 0), 0);
    }
    const IngestSummary touched = run();
    EXPECT_EQ(touched.n_skipped, 2);
    EXPECT_EQ(n_decodes["small.grib"], 1);
    EXPECT_EQ(n_decodes["big.grib"], 1);
    EXPECT_EQ(run().n_skipped, 2);  // known quickly again: the new identities were stored
}
