#pragma once
// Decoding one GRIB file into the values its messages contribute at the launch site.

#include "core/field_value.hpp"
#include "ingest/message_info.hpp"
#include "ingest/site_interpolator.hpp"

#include <cstdint>
#include <filesystem>
#include <functional>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

namespace bdisp::ingest {

class GribFile;

struct DecodeOptions {
    InterpMethod interp = InterpMethod::bilinear;
    /// Forecasts at step 0 stand in for analyses (see SelectOptions).
    bool analysis_from_step0 = false;
    /// With bilinear weights, a field of simple packing without a bitmap is read up to its packed
    /// values only, and then the bits of the stencil's values alone (GribFile headers_only; issue
    /// 13's byte floor). false reads every message whole (the same values: tests and benchmarks
    /// compare the two). The decode worker always uses the default.
    bool headers_only = true;
    /// A message of a kind seen before (its HeaderTemplate) on a grid seen before is classified from
    /// what ecCodes said of that kind and decoded from its bytes, without an ecCodes handle
    /// (TemplateCache; docs/ingest.md, "Header templates"). false asks ecCodes of every message
    /// (the same results: tests and benchmarks compare the two).
    bool header_templates = true;
};

/// What one file gave.
struct FileDecodeResult {
    std::string path;
    std::vector<FieldValue> values;            ///< one per used message, in file order
    long n_messages = 0;                       ///< messages read
    long n_used = 0;                           ///< messages that gave a value
    long n_skipped = 0;                        ///< messages not wanted (n_messages = n_used + n_skipped)
    std::map<std::string, long> skip_reasons;  ///< reason -> count, e.g. "shortName r" -> 12
    /// One sentence per wanted message that gives no value, naming it and why, e.g. "message 3, t
    /// at 1 Pa, is not stored: its bitmap marks every grid point around the site missing (0 of
    /// the field's 2664 points have a value)".
    std::vector<std::string> notes;
    /// XXH64 of the file's bytes (db::file_content_hash's) when the decode read every one of them
    /// (GribFile::content_hash: no message read headers only); empty otherwise.
    std::string content_hash;
};

/// The sentence for a file none of whose messages is a field bdisp uses, naming what it found
/// (the skip reasons with their counts) and what bdisp needs; empty when some message is used or
/// the file has none.
std::string nothing_used_text(const FileDecodeResult& r);

/// A site's position, degrees: latitude in [-90, 90], longitude in either convention.
struct SitePosition {
    double lat_deg = 0.0;
    double lon_deg = 0.0;
};

/// What one file gave for each site of a decoder of several sites.
struct SitesDecodeResult {
    std::vector<FileDecodeResult> sites;  ///< one per site, in the decoder's order
    /// One per site: empty, or the sentence the decode of that site alone would have thrown (the
    /// site outside the grid, a stencil point outside the values); that site's result is then empty.
    std::vector<std::string> errors;
};

/// A window of reference times (seconds since 1970-01-01 UTC, inclusive): a message whose reference
/// time (reference_time_s, from its bytes: the base time of a forecast) lies outside it is passed
/// over without an ecCodes handle, as skipped with the reason "reference time outside the runs
/// asked for". A message whose reference time cannot be read from its bytes is decoded.
struct ReferenceWindow {
    std::int64_t first_s = 0;
    std::int64_t last_s = 0;
};

/// Decodes files for one site, or for several from one read of each message (each message is
/// classified once and its values read at every site's stencil). Reuses interpolation weights
/// across messages and files of the same grid geometry. Thread-safe: several threads may call
/// decode_file on one decoder.
class SiteDecoder {
public:
    /// site_lat_deg in [-90, 90]; site_lon_deg in either convention (-180..180 or 0..360).
    SiteDecoder(double site_lat_deg, double site_lon_deg, DecodeOptions options = {});
    /// Several sites, at least one; each as the one-site constructor checks it.
    explicit SiteDecoder(const std::vector<SitePosition>& sites, DecodeOptions options = {});

    /// Streams the messages of the file, classifies each (classify_message) and reads the values
    /// of wanted messages only at the few grid points the site needs. Throws DataError/GribError
    /// naming the file (and the message number) for a file that is not GRIB, a truncated message,
    /// a spectral field, a site outside the grid; nothing is returned for a file that fails.
    /// on_message (optional) is called with each message's number before it is decoded (the
    /// supervisor of an isolated decode names the message a crash happened in).
    /// Of a decoder of several sites: the first site's result.
    FileDecodeResult decode_file(const std::filesystem::path& path, const std::function<void(long)>& on_message = {},
                                 const std::optional<ReferenceWindow>& window = std::nullopt) const;

    /// Every site's result from one read of the file. Throws, as decode_file, for what fails for the
    /// file whatever the site (not GRIB, truncated, ...); what fails for one site only is that
    /// site's entry of SitesDecodeResult::errors, and the other sites go on.
    SitesDecodeResult decode_sites(const std::filesystem::path& path, const std::function<void(long)>& on_message = {},
                                   const std::optional<ReferenceWindow>& window = std::nullopt) const;

    /// The same for a file's bytes in memory, read as the file `name` (the fuzz target: no file
    /// written per input).
    FileDecodeResult decode_bytes(const unsigned char* data, std::size_t size, const std::string& name) const;

    const DecodeOptions& options() const noexcept { return m_options; }
    std::size_t n_sites() const noexcept { return m_caches.size(); }
    /// Number of distinct grid geometries seen so far.
    std::size_t n_grids() const { return m_caches.front()->size(); }

private:
    // each_site_throws: a site's error is thrown (one site); else kept in the result's errors.
    SitesDecodeResult decode(GribFile& file, const std::function<void(long)>& on_message, bool each_site_throws,
                             const std::optional<ReferenceWindow>& window = std::nullopt) const;
    DecodeOptions m_options;
    std::vector<std::shared_ptr<SiteWeightCache>> m_caches;  // one per site
    std::shared_ptr<ConceptCache> m_concepts;
    std::shared_ptr<TemplateCache> m_templates;
};

namespace detail {
/// The values at `index` (0-based) of a simple-packed field without bitmap, decoded from the
/// message bytes; false (out unspecified) when the message is not of that kind. Exposed for tests.
bool decode_simple_elements(codes_handle* h, const std::vector<int>& index, std::vector<double>& out);
}  // namespace detail

/// Convenience: decodes one file with a fresh decoder.
FileDecodeResult decode_file(const std::filesystem::path& path, double site_lat_deg, double site_lon_deg,
                             const DecodeOptions& options = {});

}  // namespace bdisp::ingest
