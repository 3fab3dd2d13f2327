#pragma once
// Ingesting many files into the catalog: decoding on worker threads, ONE writer (the calling
// thread) committing one transaction per file in sorted path order, so the catalog's content does
// not depend on the number of threads or on which decode finishes first.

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

struct IngestOptions {
    int n_threads = 2;           ///< decoding threads, 1..64
    std::string decode_options;  ///< stored with each source; a change re-ingests the file
};

/// Counters so far, passed to the progress callback after each file.
struct IngestProgress {
    long n_files_total = 0;
    long n_files_done = 0;
    long n_messages = 0;  ///< messages read in the files decoded so far
    long n_profiles = 0;  ///< distinct profiles stored (complete) so far
    double seconds = 0.0;
};

struct IngestSummary {
    long n_files = 0;
    long n_ok = 0;
    long n_failed = 0;
    long n_skipped = 0;   ///< same content hash and decode options as an ok source
    long n_replaced = 0;  ///< of the ok ones, paths ingested before with other content
    long n_messages = 0;
    long n_values = 0;
    long n_profiles_stored = 0;                     ///< distinct profiles this run wrote that are complete after it
    long n_incomplete = 0;                          ///< keys this run touched that are incomplete after it
    std::vector<db::IncompleteProfile> incomplete;  ///< those keys and what is missing
    long n_incomplete_site = 0;                     ///< every key of the site kept aside as incomplete
    double seconds = 0.0;
    double writer_seconds = 0.0;  ///< of those, spent in catalog transactions (the rest: waiting for decodes)
};

/// Ingests `files` (absolute paths; sorted and de-duplicated here) for `site`. A file whose
/// content hash and decode options match an ok source is skipped without decoding. A file that
/// fails (decoder error, values disagreeing with the catalog, assembler error) is recorded with
/// record_failed() and reported through `on_file_error`; the others go on. DbError from SQLite
/// stops the run (after the worker threads have stopped) and is rethrown.
IngestSummary ingest_files(db::Catalog& catalog, const db::Site& site, std::vector<std::filesystem::path> files,
                           const FileDecoder& decode, const db::ProfileAssembler& assemble,
                           const IngestOptions& options, std::optional<std::int64_t> run_id,
                           const std::function<void(const IngestProgress&)>& on_progress,
                           const std::function<void(const std::string&)>& on_file_error);

}  // namespace bdisp::pipeline
