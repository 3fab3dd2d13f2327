#pragma once
// Sequential reading of the GRIB messages of one file (RAII over the FILE* and each handle).

#include "ingest/codes.hpp"
#include "ingest/grib_scan.hpp"

#include <cstdio>
#include <deque>
#include <filesystem>
#include <memory>
#include <optional>
#include <string>

namespace bdisp::ingest {

/// One GRIB message (one field), checked on its bytes before ecCodes saw it (grib_scan.hpp),
/// its ecCodes handle (values are decoded lazily) and its 1-based index in its file.
struct GribMessage {
    std::vector<unsigned char> bytes;  ///< the message; the handle reads them (declared first: outlives it)
    CodesHandle handle;
    std::string grid_key;  ///< the bytes of its grid definition: equal keys, equal grids
    long index = 0;
    codes_handle* get() const noexcept { return handle.get(); }
};

/// A GRIB file opened for sequential reading. Movable, not copyable.
/// Every message is read by bdisp (not by ecCodes' file reader) and checked on its bytes
/// (check_and_split_message) before ecCodes sees it. Multi-field messages (sections 2-7 repeated,
/// as NCEP writes u and v) are split by bdisp into one single-field message per field, as grib_ls
/// and grib_get count them: "message" numbers count fields. ecCodes' multi-field mode (a global
/// flag whose re-read of corrupt messages crashed, issues 14 and 16) is never used.
/// Several GribFiles may be read on different threads at once.
class GribFile {
public:
    /// Opens the file. Throws DataError naming the file when it cannot be opened.
    explicit GribFile(const std::filesystem::path& path);
    ~GribFile();
    GribFile(GribFile&&) noexcept = default;
    GribFile& operator=(GribFile&&) noexcept = default;

    /// The next message, or nullopt at the end of the file. Throws DataError naming the file when
    /// it holds no GRIB message at all, or none in its first max_gap_bytes ("not a GRIB file: no
    /// GRIB message found"), GribError naming the file and the message number for a truncated or
    /// corrupt message (with what is wrong with it).
    std::optional<GribMessage> next();

    /// The longest run of bytes searched for the "GRIB" indicator, at the start of the file and
    /// between messages (1 MiB): /dev/zero or a sparse file ends quickly.
    static constexpr std::uint64_t max_gap_bytes = std::uint64_t{1} << 20;

    /// Number of messages returned so far.
    long messages_read() const noexcept { return m_count; }
    const std::string& path() const noexcept { return m_path; }

private:
    struct FileClose {
        void operator()(std::FILE* f) const noexcept { std::fclose(f); }
    };
    std::string m_path;
    void read_next_message();

    std::unique_ptr<std::FILE, FileClose> m_file;
    long m_count = 0;
    std::deque<GribFieldBytes> m_pending;  ///< fields of the current message not returned yet
};

/// True when the file starts with the four bytes "GRIB" (cheap test for files without a GRIB
/// extension during a directory walk). False when it cannot be read.
bool looks_like_grib(const std::filesystem::path& path);

}  // namespace bdisp::ingest
