#include "pipeline/ingest_run.hpp"

#include "core/error.hpp"
#include "db/content_hash.hpp"

#include <sys/stat.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstring>
#include <mutex>
#include <set>
#include <thread>

namespace bdisp::pipeline {
namespace {

enum class Outcome { pending, skipped, decoded, failed };

struct Slot {
    Outcome outcome = Outcome::pending;
    db::SourceFile file;
    db::DecodedFile decoded;
    std::string error;
};

db::SourceFile describe_file(const std::filesystem::path& path, const std::string& decode_options) {
    struct stat st {};
    if (::stat(path.c_str(), &st) != 0) throw DataError("cannot read " + path.string() + ": " + std::strerror(errno));
    db::SourceFile f;
    f.path = path.string();
    f.size_bytes = static_cast<std::int64_t>(st.st_size);
    f.mtime = static_cast<UtcSeconds>(st.st_mtime);
    f.decode_options = decode_options;
    // A device or pipe (/dev/zero) is not hashed (its reading may never end); its decoding says
    // what it holds.
    if (S_ISREG(st.st_mode)) f.content_hash = db::file_content_hash(path);
    return f;
}

}  // namespace

IngestSummary ingest_files(db::Catalog& catalog, const db::Site& site, std::vector<std::filesystem::path> files,
                           const FileDecoder& decode, const db::ProfileAssembler& assemble,
                           const IngestOptions& options, std::optional<std::int64_t> run_id,
                           const std::function<void(const IngestProgress&)>& on_progress,
                           const std::function<void(const std::string&)>& on_file_error) {
    const auto start = std::chrono::steady_clock::now();
    auto elapsed = [&] { return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count(); };
    if (options.n_threads < 1 || options.n_threads > 64)
        throw DataError("the number of decoding threads must be in 1..64, not " + std::to_string(options.n_threads));

    std::sort(files.begin(), files.end());
    files.erase(std::unique(files.begin(), files.end()), files.end());
    const std::size_t n = files.size();

    // What is already in: read once by the writer before the workers start, then only read.
    const std::map<std::string, db::SourceRecord> known = catalog.sources(site.id);

    std::vector<Slot> slots(n);
    std::mutex mutex;
    std::condition_variable slot_ready;    // a worker finished a slot
    std::condition_variable window_moved;  // the writer consumed a slot
    std::size_t next_to_claim = 0;
    std::size_t next_to_write = 0;
    bool stop = false;
    // Decoded files wait in memory for their turn; the window bounds how far decoding runs ahead.
    const std::size_t window = static_cast<std::size_t>(options.n_threads) * 4;

    auto worker = [&] {
        for (;;) {
            std::size_t i;
            {
                std::unique_lock lock(mutex);
                window_moved.wait(lock, [&] { return stop || next_to_claim < next_to_write + window; });
                if (stop || next_to_claim >= n) return;
                i = next_to_claim++;
            }
            Slot s;
            try {
                s.file = describe_file(files[i], options.decode_options);
                const auto it = known.find(s.file.path);
                if (it != known.end() && it->second.status == "ok" &&
                    it->second.file.content_hash == s.file.content_hash &&
                    it->second.file.decode_options == s.file.decode_options) {
                    s.outcome = Outcome::skipped;
                } else {
                    s.decoded = decode(files[i]);
                    s.outcome = Outcome::decoded;
                }
            } catch (const std::exception& e) {
                s.outcome = Outcome::failed;
                s.error = e.what();
                if (s.file.path.empty()) s.file.path = files[i].string();
            }
            {
                std::lock_guard lock(mutex);
                slots[i] = std::move(s);
            }
            slot_ready.notify_all();
        }
    };

    IngestSummary sum;
    std::set<ProfileKey> incomplete_touched;
    std::set<ProfileKey> stored_keys;  // complete after the last file of this run that touched them
    sum.n_files = static_cast<long>(n);
    IngestProgress progress;
    progress.n_files_total = static_cast<long>(n);

    std::vector<std::jthread> threads;
    // Stops and joins the workers on every way out of this function, exceptions included.
    struct Stopper {
        std::mutex& m;
        bool& stop;
        std::condition_variable& cv;
        std::vector<std::jthread>& threads;
        ~Stopper() {
            {
                std::lock_guard lock(m);
                stop = true;
            }
            cv.notify_all();
            threads.clear();  // joins
        }
    } stopper{mutex, stop, window_moved, threads};
    const std::size_t n_threads =
        std::min<std::size_t>(static_cast<std::size_t>(options.n_threads), std::max<std::size_t>(n, 1));
    for (std::size_t t = 0; t < n_threads; ++t) threads.emplace_back(worker);

    for (std::size_t i = 0; i < n; ++i) {
        Slot s;
        {
            std::unique_lock lock(mutex);
            slot_ready.wait(lock, [&] { return slots[i].outcome != Outcome::pending; });
            s = std::move(slots[i]);
            slots[i] = Slot{};
            slots[i].outcome = Outcome::skipped;  // consumed
            next_to_write = i + 1;
        }
        window_moved.notify_all();

        const auto write_start = std::chrono::steady_clock::now();
        if (s.outcome == Outcome::decoded) {
            sum.n_messages += s.decoded.n_messages;
            try {
                const db::FileIngestResult r = catalog.ingest_file(site, s.file, s.decoded, assemble, run_id);
                ++sum.n_ok;
                if (r.replaced) ++sum.n_replaced;
                sum.n_values += r.n_values;
                for (const auto& k : r.complete_keys) stored_keys.insert(k);
                for (const auto& k : r.removed_keys) stored_keys.erase(k);
                for (const auto& inc : r.incomplete) {
                    incomplete_touched.insert(inc.key);
                    stored_keys.erase(inc.key);
                }
                sum.n_profiles_stored = static_cast<long>(stored_keys.size());
            } catch (const DbError&) {
                throw;  // the catalog itself is in trouble: stop
            } catch (const Error& e) {
                s.outcome = Outcome::failed;
                s.error = e.what();
            }
        } else if (s.outcome == Outcome::skipped) {
            ++sum.n_skipped;
        }
        if (s.outcome == Outcome::failed) {
            ++sum.n_failed;
            catalog.record_failed(site, s.file, s.decoded.n_messages, s.error, run_id);
            if (on_file_error) on_file_error(s.error);
        }
        sum.writer_seconds += std::chrono::duration<double>(std::chrono::steady_clock::now() - write_start).count();
        progress.n_files_done = static_cast<long>(i + 1);
        progress.n_messages = sum.n_messages;
        progress.n_profiles = sum.n_profiles_stored;
        progress.seconds = elapsed();
        if (on_progress) on_progress(progress);
    }
    const auto all_incomplete = catalog.incomplete_profiles(site.id);
    sum.n_incomplete_site = static_cast<long>(all_incomplete.size());
    for (const auto& inc : all_incomplete)
        if (incomplete_touched.count(inc.key)) sum.incomplete.push_back(inc);
    sum.n_incomplete = static_cast<long>(sum.incomplete.size());
    sum.seconds = elapsed();
    return sum;
}

}  // namespace bdisp::pipeline
