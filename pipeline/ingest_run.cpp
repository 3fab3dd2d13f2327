#include "pipeline/ingest_run.hpp"

#include "core/error.hpp"
#include "core/ordered_queue.hpp"
#include "core/wire.hpp"
#include "db/content_hash.hpp"
#include "db/value_sets.hpp"

#include <fmt/format.h>

#include <sys/stat.h>

#include <algorithm>
#include <chrono>
#include <condition_variable>
#include <cstring>
#include <map>
#include <mutex>
#include <set>
#include <thread>

namespace bdisp::pipeline {
namespace {

enum class Outcome : unsigned { pending, skipped, decoded, failed };

struct SiteSlot {
    Outcome outcome = Outcome::pending;
    db::DecodedFile decoded;
    std::string error;
    bool refresh_identity = false;  // skipped by its content hash: store its new quick identity
    // The decoded values grouped by key with each key's profile assembled alone, made on the
    // decoding thread so that the writer only writes (db::prepare_value_sets).
    bool prepared = false;
    std::vector<db::KeyValueSet> sets;
};

struct Slot {
    bool ready = false;
    db::SourceFile file;
    std::vector<SiteSlot> sites;
};

// What identifies an ok source of a site.
struct KnownSource {
    std::string content_hash, decode_options, quick_hash;
};
// The ok sources of each site by path.
using Known = std::vector<std::map<std::string, KnownSource>>;

db::SourceFile describe_file(const std::filesystem::path& path, const std::string& decode_options) {
    struct stat st {};
    if (::stat(path.c_str(), &st) != 0) throw DataError("cannot read " + path.string() + ": " + std::strerror(errno));
    db::SourceFile f;
    f.path = path.string();
    f.size_bytes = static_cast<std::int64_t>(st.st_size);
    f.mtime = static_cast<UtcSeconds>(st.st_mtime);
    f.decode_options = decode_options;
    // A device or pipe (/dev/zero) is not hashed (its reading may never end); its decoding says
    // what it holds. A file the quick identity reads whole (at most 1 MiB) has its content hash
    // from the same bytes; a larger one's is left to the caller: an unchanged file needs only the
    // quick identity, and a new one's is the decoder's when it reads the file whole
    // (docs/catalog.md, "Unchanged files").
    if (S_ISREG(st.st_mode)) {
        db::FileIdentity id = db::file_identity(
            path, f.size_bytes, static_cast<std::int64_t>(st.st_mtim.tv_sec) * 1000000000 + st.st_mtim.tv_nsec);
        f.quick_hash = std::move(id.quick_hash);
        f.content_hash = std::move(id.content_hash);
    }
    return f;
}

// Stats and hashes the file, skips the sites whose ok source matches, decodes it for the others
// and, with an assembler, prepares their value sets.
Slot make_slot(const std::filesystem::path& path, const Known& known, const SitesFileDecoder& decode,
               const std::string& decode_options, const db::ProfileAssembler* assemble) {
    Slot s;
    s.sites.resize(known.size());
    try {
        s.file = describe_file(path, decode_options);
        const bool regular = !s.file.quick_hash.empty();
        // Skipped: the same decode options and the same quick identity, or else the same content.
        auto skip_when = [&](auto same, bool refresh) {
            bool any = false;
            for (std::size_t k = 0; k < known.size(); ++k) {
                if (s.sites[k].outcome == Outcome::skipped) continue;
                const auto it = known[k].find(s.file.path);
                if (it != known[k].end() && it->second.decode_options == s.file.decode_options && same(it->second)) {
                    s.sites[k].outcome = Outcome::skipped;
                    s.sites[k].refresh_identity = refresh;
                } else {
                    any = true;
                }
            }
            return any;
        };
        bool any = skip_when([&](const KnownSource& k) { return regular && k.quick_hash == s.file.quick_hash; }, false);
        // A large file is hashed whole before its decode only where a source of its path has a
        // content hash to compare with (it was read whole when it was decoded, or by an older
        // bdisp): a large file read at the byte floor is known by its quick identity alone, and a
        // touch decodes it again (docs/catalog.md, "Unchanged files").
        if (any && regular && s.file.content_hash.empty()) {
            bool comparable = false;
            for (std::size_t k = 0; k < known.size() && !comparable; ++k) {
                if (s.sites[k].outcome == Outcome::skipped) continue;
                const auto it = known[k].find(s.file.path);
                comparable = it != known[k].end() && !it->second.content_hash.empty();
            }
            if (comparable) s.file.content_hash = db::file_content_hash(path);
        }
        if (any && !s.file.content_hash.empty())
            any = skip_when([&](const KnownSource& k) { return k.content_hash == s.file.content_hash; }, true);
        if (any) {
            std::vector<SiteDecoded> d = decode(path);
            if (d.size() != known.size())
                throw DataError(fmt::format("the decoder of {} gave {} sites' values for {}", path.string(), d.size(),
                                            known.size()));
            // The decoder's content hash, when it read every byte (one read of the file for both).
            for (std::size_t k = 0; k < known.size() && s.file.content_hash.empty(); ++k)
                s.file.content_hash = d[k].decoded.content_hash;
            for (std::size_t k = 0; k < known.size(); ++k) {
                if (s.sites[k].outcome == Outcome::skipped) continue;
                s.sites[k].outcome = d[k].error.empty() ? Outcome::decoded : Outcome::failed;
                s.sites[k].error = std::move(d[k].error);
                s.sites[k].decoded = std::move(d[k].decoded);
                if (assemble && s.sites[k].outcome == Outcome::decoded) {
                    s.sites[k].sets = db::prepare_value_sets(s.file.path, s.sites[k].decoded, assemble);
                    s.sites[k].prepared = true;
                }
            }
        }
    } catch (const std::exception& e) {
        for (auto& site : s.sites) {
            if (site.outcome == Outcome::skipped) continue;
            site = SiteSlot{};
            site.outcome = Outcome::failed;
            site.error = e.what();
        }
        if (s.file.path.empty()) s.file.path = path.string();
    }
    s.ready = true;
    return s;
}

// Decodes the files `share` (indexes into `files`, increasing) on worker threads, at most a window
// of them ahead of the consumer, which takes them in that order.
class DecodeQueue {
public:
    DecodeQueue(const std::vector<std::filesystem::path>& files, std::vector<std::size_t> share, const Known& known,
                const SitesFileDecoder& decode, const IngestOptions& options, const db::ProfileAssembler* assemble)
        : m_files(files),
          m_share(std::move(share)),
          m_known(known),
          m_decode(decode),
          m_options(options),
          m_assemble(assemble),
          // Decoded files wait in memory for their turn: the window bounds how many.
          m_queue(m_share.size(), static_cast<std::size_t>(std::max(options.n_threads, 1)),
                  static_cast<std::size_t>(std::max(options.n_threads, 1)) * 4, [this] {
                      return [this](std::size_t k) {
                          return make_slot(m_files[m_share[k]], m_known, m_decode, m_options.decode_options,
                                           m_assemble);
                      };
                  }) {}

    // The next file of the share, when decoded.
    Slot take() { return m_queue.take(); }
    // Waits at most `timeout` for the next file; whether take() would not wait.
    bool wait_ready_for(std::chrono::duration<double> timeout) { return m_queue.wait_ready_for(timeout); }

private:
    const std::vector<std::filesystem::path>& m_files;
    const std::vector<std::size_t> m_share;
    const Known& m_known;
    const SitesFileDecoder& m_decode;
    const IngestOptions& m_options;
    const db::ProfileAssembler* m_assemble;  // null: the writer prepares the value sets
    OrderedQueue<Slot> m_queue;              // last: its workers stop before the members they use
};

std::string encode_known(const Known& known) {
    wire::Writer o;
    o.raw<std::uint64_t>(known.size());
    for (const auto& site : known) {
        o.raw<std::uint64_t>(site.size());
        for (const auto& [path, id] : site) {
            o.str(path);
            o.str(id.content_hash);
            o.str(id.decode_options);
            o.str(id.quick_hash);
        }
    }
    return o.take();
}

Known decode_known(const std::string& bytes) {
    wire::Reader in(bytes);
    Known known(in.raw<std::uint64_t>());
    for (auto& site : known) {
        const auto n = in.raw<std::uint64_t>();
        for (std::uint64_t i = 0; i < n; ++i) {
            std::string path = in.str();
            KnownSource& k = site[path];
            k.content_hash = in.str();
            k.decode_options = in.str();
            k.quick_hash = in.str();
        }
    }
    return known;
}

std::string encode_slot(std::size_t index, const Slot& s) {
    wire::Writer o;
    o.raw<std::uint64_t>(index);
    o.str(s.file.path);
    o.raw(s.file.size_bytes);
    o.raw(s.file.mtime);
    o.str(s.file.content_hash);
    o.str(s.file.decode_options);
    o.str(s.file.quick_hash);
    o.raw<std::uint64_t>(s.sites.size());
    for (const SiteSlot& site : s.sites) {
        o.u8(static_cast<unsigned>(site.outcome));
        o.u8(site.refresh_identity ? 1 : 0);
        o.str(site.error);
        o.raw(site.decoded.n_messages);
        o.raw(site.decoded.n_skipped);
        o.raw<std::uint64_t>(site.decoded.notes.size());
        for (const auto& n : site.decoded.notes) o.str(n);
        wire::put_field_values(o, site.decoded.values);
    }
    return o.take();
}

Slot decode_slot(const std::string& bytes, std::size_t expected_index, std::size_t n_sites, int from) {
    wire::Reader in(bytes);
    const auto index = in.raw<std::uint64_t>();
    Slot s;
    s.file.path = in.str();
    s.file.size_bytes = in.raw<std::int64_t>();
    s.file.mtime = in.raw<UtcSeconds>();
    s.file.content_hash = in.str();
    s.file.decode_options = in.str();
    s.file.quick_hash = in.str();
    s.sites.resize(in.raw<std::uint64_t>());
    if (index != expected_index || s.sites.size() != n_sites)
        throw DataError(fmt::format("rank {} sent file {} for {} sites where rank 0 waited for file {} for {} sites",
                                    from, index, s.sites.size(), expected_index, n_sites));
    for (SiteSlot& site : s.sites) {
        site.outcome = static_cast<Outcome>(in.u8());
        site.refresh_identity = in.u8() == 1;
        site.error = in.str();
        site.decoded.n_messages = in.raw<long>();
        site.decoded.n_skipped = in.raw<long>();
        const auto n_notes = in.raw<std::uint64_t>();
        for (std::uint64_t i = 0; i < n_notes; ++i) site.decoded.notes.push_back(in.str());
        site.decoded.values = wire::get_field_values(in);
    }
    s.ready = true;
    return s;
}

void sort_unique(std::vector<std::filesystem::path>& files) {
    std::sort(files.begin(), files.end());
    files.erase(std::unique(files.begin(), files.end()), files.end());
}

void check_threads(const IngestOptions& options) {
    if (options.n_threads < 1 || options.n_threads > 64)
        throw DataError("the number of decoding threads must be in 1..64, not " + std::to_string(options.n_threads));
}

std::vector<std::size_t> share_of(int rank, int n_ranks, std::size_t n_files) {
    std::vector<std::size_t> share;
    for (std::size_t i = 0; i < n_files; ++i)
        if (owner_rank(i, n_ranks) == rank) share.push_back(i);
    return share;
}

// Texts said once for every site that has them, else prefixed with the site.
void add_site_texts(const std::vector<std::pair<std::string, std::vector<std::string>>>& by_site, std::size_t n_sites,
                    std::vector<std::string>& out) {
    std::map<std::string, std::size_t> count;
    for (const auto& [site, texts] : by_site)
        for (const auto& t : std::set<std::string>(texts.begin(), texts.end())) ++count[t];
    std::set<std::string> said;
    for (const auto& [site, texts] : by_site)
        for (const auto& t : texts) {
            if (n_sites == 1 || (count[t] == n_sites && by_site.size() == n_sites)) {
                if (said.insert(t).second) out.push_back(t);
            } else {
                out.push_back(fmt::format("site '{}': {}", site, t));
            }
        }
}

}  // namespace

IngestSummary ingest_sites(db::Catalog& catalog, const std::vector<db::Site>& sites,
                           std::vector<std::filesystem::path> files, const SitesFileDecoder& decode,
                           const db::ProfileAssembler& assemble, const IngestOptions& options,
                           std::optional<std::int64_t> run_id,
                           const std::function<void(const IngestProgress&)>& on_progress,
                           const std::function<void(const std::string&)>& on_file_error) {
    const auto start = std::chrono::steady_clock::now();
    auto elapsed = [&] { return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count(); };
    check_threads(options);
    if (sites.empty()) throw DataError("an ingest needs at least one site");
    sort_unique(files);
    const std::size_t n = files.size();
    const std::size_t n_sites = sites.size();
    const int n_ranks = options.peers ? options.peers->size() : 1;

    // What is already in: read once by the writer before the workers start, then only read.
    Known known(n_sites);
    for (std::size_t k = 0; k < n_sites; ++k)
        for (const auto& [path, rec] : catalog.sources(sites[k].id))
            if (rec.status == "ok")
                known[k][path] = {rec.file.content_hash, rec.file.decode_options, rec.file.quick_hash};
    if (n_ranks > 1) (void)options.peers->broadcast(encode_known(known));

    IngestSummary sum;
    sum.n_files = static_cast<long>(n);
    sum.n_sites = static_cast<long>(n_sites);
    std::vector<std::set<ProfileKey>> incomplete_touched(n_sites);
    std::vector<std::set<ProfileKey>> stored_keys(
        n_sites);  // complete after the last file of this run that touched them
    auto n_stored = [&] {
        long total = 0;
        for (const auto& s : stored_keys) total += static_cast<long>(s.size());
        return total;
    };
    IngestProgress progress;
    progress.n_files_total = static_cast<long>(n);

    // Files are committed in batches of about batch_seconds (one transaction, a savepoint per file):
    // a transaction per file cost more than the writes of a small file. The writer waits for the
    // next decode with the batch open only until the batch is batch_seconds old, then commits and
    // waits on: the write lock is never held idle for longer (another ingest of the catalog waits
    // for it), and a slow or hung decode never keeps what was written before it uncommitted.
    constexpr double batch_seconds = 0.25;
    auto batch_start = std::chrono::steady_clock::now();
    auto commit = [&] {
        if (!catalog.in_batch()) return;
        const auto t0 = std::chrono::steady_clock::now();
        catalog.commit_batch();
        sum.writer_seconds += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
        progress.n_files_committed = progress.n_files_done;
        progress.n_messages_committed = progress.n_messages;
        progress.n_profiles_committed = progress.n_profiles;
        if (on_progress) on_progress(progress);
    };

    DecodeQueue queue(files, share_of(0, n_ranks, n), known, decode, options, &assemble);
    auto write_all = [&] {
        for (std::size_t i = 0; i < n; ++i) {
            const int owner = owner_rank(i, n_ranks);
            if (owner != 0) {
                commit();
            } else if (catalog.in_batch()) {
                const double left =
                    batch_seconds -
                    std::chrono::duration<double>(std::chrono::steady_clock::now() - batch_start).count();
                if (left <= 0 || !queue.wait_ready_for(std::chrono::duration<double>(left))) commit();
            }
            Slot s = owner == 0 ? queue.take() : decode_slot(options.peers->receive(owner), i, n_sites, owner);

            const auto write_start = std::chrono::steady_clock::now();
            if (!catalog.in_batch()) {
                catalog.begin_batch();
                batch_start = write_start;
            }
            bool file_decoded = false, file_used = false;
            long file_messages = 0;
            std::vector<std::pair<std::string, std::vector<std::string>>> notes, errors;
            for (std::size_t k = 0; k < n_sites; ++k) {
                SiteSlot& site = s.sites[k];
                if (site.outcome == Outcome::decoded) {
                    file_decoded = true;
                    file_messages = site.decoded.n_messages;
                    if (!site.decoded.values.empty()) file_used = true;
                    notes.emplace_back(sites[k].name, site.decoded.notes);
                    try {
                        const db::FileIngestResult r =
                            site.prepared
                                ? catalog.ingest_file(sites[k], s.file, site.decoded, site.sets, assemble, run_id)
                                : catalog.ingest_file(sites[k], s.file, site.decoded, assemble, run_id);
                        ++sum.n_ok;
                        if (r.replaced) ++sum.n_replaced;
                        sum.n_values += r.n_values;
                        for (const auto& key : r.complete_keys) stored_keys[k].insert(key);
                        for (const auto& key : r.removed_keys) stored_keys[k].erase(key);
                        for (const auto& inc : r.incomplete) {
                            incomplete_touched[k].insert(inc.key);
                            stored_keys[k].erase(inc.key);
                        }
                    } catch (const DbError&) {
                        throw;  // the catalog itself is in trouble: stop
                    } catch (const Error& e) {
                        site.outcome = Outcome::failed;
                        site.error = e.what();
                    }
                } else if (site.outcome == Outcome::skipped) {
                    ++sum.n_skipped;
                    if (site.refresh_identity) catalog.refresh_source_identity(sites[k], s.file);
                }
                if (site.outcome == Outcome::failed) {
                    ++sum.n_failed;
                    catalog.record_failed(sites[k], s.file, site.decoded.n_messages, site.error, run_id);
                    errors.emplace_back(sites[k].name, std::vector<std::string>{site.error});
                }
            }
            sum.n_messages += file_messages;
            if (file_decoded) ++sum.n_files_decoded;
            if (file_used) ++sum.n_files_decoded_used;
            add_site_texts(notes, n_sites, sum.notes);
            if (on_file_error) {
                std::vector<std::string> said;
                add_site_texts(errors, n_sites, said);
                for (const auto& e : said) on_file_error(e);
            }
            sum.n_profiles_stored = n_stored();
            sum.writer_seconds += std::chrono::duration<double>(std::chrono::steady_clock::now() - write_start).count();
            progress.n_files_done = static_cast<long>(i + 1);
            progress.n_messages = sum.n_messages;
            progress.n_profiles = sum.n_profiles_stored;
            progress.seconds = elapsed();
            if (i + 1 == n ||
                std::chrono::duration<double>(std::chrono::steady_clock::now() - batch_start).count() >= batch_seconds)
                commit();
            else if (on_progress)
                on_progress(progress);
        }
    };
    try {
        write_all();
    } catch (const DbError&) {
        throw;  // the catalog itself is in trouble: the open batch is rolled back
    } catch (...) {
        catalog.commit_batch();  // the files written before what failed stay in
        throw;
    }
    for (std::size_t k = 0; k < n_sites; ++k) {
        const auto all_incomplete = catalog.incomplete_profiles(sites[k].id);
        sum.n_incomplete_site += static_cast<long>(all_incomplete.size());
        for (const auto& inc : all_incomplete)
            if (incomplete_touched[k].count(inc.key)) {
                sum.incomplete.push_back(inc);
                sum.incomplete_site.push_back(sites[k].name);
            }
    }
    sum.n_incomplete = static_cast<long>(sum.incomplete.size());
    sum.seconds = elapsed();
    return sum;
}

IngestSummary ingest_files(db::Catalog& catalog, const db::Site& site, std::vector<std::filesystem::path> files,
                           const FileDecoder& decode, const db::ProfileAssembler& assemble,
                           const IngestOptions& options, std::optional<std::int64_t> run_id,
                           const std::function<void(const IngestProgress&)>& on_progress,
                           const std::function<void(const std::string&)>& on_file_error) {
    const SitesFileDecoder one = [&decode](const std::filesystem::path& path) {
        return std::vector<SiteDecoded>{{decode(path), {}}};
    };
    return ingest_sites(catalog, {site}, std::move(files), one, assemble, options, run_id, on_progress, on_file_error);
}

void serve_decodes(std::vector<std::filesystem::path> files, std::size_t n_sites, const SitesFileDecoder& decode,
                   const IngestOptions& options) {
    check_threads(options);
    if (!options.peers || options.peers->rank() == 0)
        throw DataError("serve_decodes runs on the ranks other than 0 of a distributed ingest");
    sort_unique(files);
    const Known known = decode_known(options.peers->broadcast({}));
    if (known.size() != n_sites)
        throw DataError(
            fmt::format("rank 0 ingests {} sites, rank {} {}", known.size(), options.peers->rank(), n_sites));
    const std::vector<std::size_t> share = share_of(options.peers->rank(), options.peers->size(), files.size());
    DecodeQueue queue(files, share, known, decode, options, nullptr);
    for (const std::size_t i : share) options.peers->send(0, encode_slot(i, queue.take()));
}

}  // namespace bdisp::pipeline
