#pragma once
// Ingesting many files into the catalog: decoding on worker threads, ONE writer (the calling
// thread) writing each file and site in sorted path order (a savepoint per file, files committed
// in batches of about a quarter of a second), so the catalog's
// content does not depend on the number of threads or on which decode finishes first. Several
// sites share one decode of each file. Across processes (MPI ranks, pipeline::Peers) the ranks
// decode disjoint shares of the files and send what they decoded to rank 0, the one writer.

#include "db/catalog.hpp"

#include <filesystem>
#include <functional>
#include <optional>
#include <string>
#include <vector>

namespace bdisp::pipeline {

/// Decodes one file; called on worker threads at once (must be thread-safe). Throws bdisp::Error
/// with one sentence naming the file (and message) when the file cannot be used.
using FileDecoder = std::function<db::DecodedFile(const std::filesystem::path& path)>;

/// One site's part of a decoded file.
struct SiteDecoded {
    db::DecodedFile decoded;
    std::string error;  ///< not empty: the file fails for this site alone, with this sentence
};

/// Decodes one file for every site of the run: one entry per site, in the run's order. Thread-safe;
/// throws bdisp::Error for what fails for the file whatever the site.
using SitesFileDecoder = std::function<std::vector<SiteDecoded>(const std::filesystem::path& path)>;

/// The processes of a distributed ingest, rank 0 the writer (tools/ implements it on MPI; the
/// pipeline itself does not depend on MPI). Called from the thread that runs ingest_files only.
class Peers {
public:
    virtual ~Peers() = default;
    virtual int rank() const = 0;
    virtual int size() const = 0;
    /// Sends `bytes` to rank `to`; messages between two ranks arrive in the order sent.
    virtual void send(int to, const std::string& bytes) = 0;
    /// The next message from rank `from`.
    virtual std::string receive(int from) = 0;
    /// Rank 0's `bytes`, on every rank (a collective: every rank calls it).
    virtual std::string broadcast(const std::string& bytes) = 0;
};

/// The rank that decodes file `index` (0-based, of the sorted, de-duplicated paths) of a run over
/// `n_ranks` processes: index mod n_ranks (files of one archive are of similar size; deterministic).
inline int owner_rank(std::size_t index, int n_ranks) {
    return static_cast<int>(index % static_cast<std::size_t>(n_ranks));
}

struct IngestOptions {
    int n_threads = 2;           ///< decoding threads, 1..64 (per process)
    std::string decode_options;  ///< stored with each source; a change re-ingests the file
    Peers* peers = nullptr;      ///< the other processes; null (or one process): this one decodes all
};

/// Counters so far, passed to the progress callback after each file.
struct IngestProgress {
    long n_files_total = 0;
    long n_files_done = 0;
    long n_messages = 0;  ///< messages read in the files decoded so far
    long n_profiles = 0;  ///< distinct profiles stored (complete) so far
    /// The same counts of the files committed so far (files are committed in batches): what a run
    /// stopped now leaves in the catalog.
    long n_files_committed = 0;
    long n_messages_committed = 0;
    long n_profiles_committed = 0;
    double seconds = 0.0;
};

/// Counts over the (file, site) pairs of the run; with one site, over the files.
struct IngestSummary {
    long n_files = 0;
    long n_sites = 1;
    long n_ok = 0;
    long n_failed = 0;
    long n_skipped = 0;   ///< same content hash and decode options as an ok source
    long n_replaced = 0;  ///< of the ok ones, paths ingested before with other content
    long n_messages = 0;  ///< messages read (a file counts once whatever the number of sites)
    long n_values = 0;
    long n_profiles_stored = 0;                     ///< distinct profiles this run wrote that are complete after it
    long n_incomplete = 0;                          ///< keys this run touched that are incomplete after it
    std::vector<db::IncompleteProfile> incomplete;  ///< those keys and what is missing
    std::vector<std::string> incomplete_site;       ///< the site of each of `incomplete`
    long n_incomplete_site = 0;                     ///< every key of the sites kept aside as incomplete
    long n_files_decoded = 0;                       ///< files decoded (for some site) without a failure of the file
    long n_files_decoded_used = 0;                  ///< of those, files some message of which gave a value
    /// What the decoded files hold that is not stored (DecodedFile::notes), in path order; with
    /// several sites a note that is not every site's starts "site 'NAME': ".
    std::vector<std::string> notes;
    double seconds = 0.0;
    double writer_seconds = 0.0;  ///< of those, spent in catalog transactions (the rest: waiting for decodes)
};

/// Ingests `files` (absolute paths; sorted and de-duplicated here) for `sites` (at least one). A
/// file whose quick identity, or else content hash (where both exist: docs/catalog.md,
/// "Unchanged files"), and decode options match an ok source of every site is skipped without
/// decoding; a site whose source matches is skipped for that file. A file that fails for a site
/// (decoder error, values disagreeing with the catalog, assembler error) is recorded for that
/// site with record_failed() and reported through `on_file_error`; the others go on. DbError
/// from SQLite stops the run (after the worker threads have stopped) and is rethrown. With
/// options.peers of more than one process this is rank 0's part (the others run
/// serve_decodes): the files of other ranks (owner_rank) are received from them instead of
/// decoded here. `assemble` is called on the decoding threads too (each file's keys alone), so
/// it must be thread-safe.
IngestSummary ingest_sites(db::Catalog& catalog, const std::vector<db::Site>& sites,
                           std::vector<std::filesystem::path> files, const SitesFileDecoder& decode,
                           const db::ProfileAssembler& assemble, const IngestOptions& options,
                           std::optional<std::int64_t> run_id,
                           const std::function<void(const IngestProgress&)>& on_progress,
                           const std::function<void(const std::string&)>& on_file_error);

/// The same for one site.
IngestSummary ingest_files(db::Catalog& catalog, const db::Site& site, std::vector<std::filesystem::path> files,
                           const FileDecoder& decode, const db::ProfileAssembler& assemble,
                           const IngestOptions& options, std::optional<std::int64_t> run_id,
                           const std::function<void(const IngestProgress&)>& on_progress,
                           const std::function<void(const std::string&)>& on_file_error);

/// A rank other than 0 of a distributed ingest (options.peers): takes rank 0's list of known
/// sources, decodes its share of `files` (the same list as rank 0's) for `n_sites` sites on
/// options.n_threads threads and sends each file's result to rank 0, in path order.
void serve_decodes(std::vector<std::filesystem::path> files, std::size_t n_sites, const SitesFileDecoder& decode,
                   const IngestOptions& options);

}  // namespace bdisp::pipeline
