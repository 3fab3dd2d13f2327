#pragma once
// Sequential reading of the GRIB messages of one file (RAII over the FILE* and each handle).

#include "ingest/codes.hpp"
#include "ingest/grib_scan.hpp"

#include <cstdio>
#include <deque>
#include <filesystem>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

namespace bdisp::ingest {

/// One GRIB message (one field), checked on its bytes before ecCodes saw it (grib_scan.hpp),
/// its ecCodes handle (values are decoded lazily) and its 1-based index in its file.
struct GribMessage {
    /// The message; the handle reads them (declared first: outlives it). With headers_only, its
    /// bytes up to its first packed value only, and the handle is ecCodes' partial handle of them:
    /// header keys only, no values (read them with GribFile::simple_values).
    std::vector<unsigned char> bytes;
    CodesHandle handle;
    std::string grid_key;  ///< the bytes of its grid definition: equal keys, equal grids
    long index = 0;
    std::optional<SimplePacking> simple;  ///< simple packing without a bitmap: values by GribFile::simple_values
    std::uint64_t offset = 0;             ///< byte offset of the message in its file
    bool headers_only = false;
    codes_handle* get() const noexcept { return handle.get(); }
};

/// A GRIB file opened for sequential reading. Movable, not copyable.
/// Every message is read by bdisp (not by ecCodes' file reader) and checked on its bytes
/// (check_and_split_message) before ecCodes sees it. Multi-field messages (sections 2-7 repeated,
/// as NCEP writes u and v) are split by bdisp into one single-field message per field, as grib_ls
/// and grib_get count them: "message" numbers count fields. ecCodes' multi-field mode (a global
/// flag whose re-read of corrupt messages crashed; docs/robustness.md) is never used.
/// Several GribFiles may be read on different threads at once.
class GribFile {
public:
    /// Opens the file. Throws DataError naming the file when it cannot be opened. With
    /// `headers_only`, a single-field message of simple packing without a bitmap is read only up
    /// to its packed values (and its last four bytes; read_raw_message): its handle knows the
    /// header keys and not the values, which simple_values reads, only those asked for (docs/ingest.md:
    /// a global field's 2 MB are never read for the 4 values around a site).
    explicit GribFile(const std::filesystem::path& path, bool headers_only = false);
    /// Reads `size` bytes in memory (not copied: they must outlive the GribFile) as if they were
    /// the file `name` (messages name it), through fmemopen: the fuzz target reads its input so.
    GribFile(const unsigned char* data, std::size_t size, std::string name, bool headers_only = false);
    ~GribFile();
    GribFile(GribFile&&) noexcept = default;
    GribFile& operator=(GribFile&&) noexcept = default;

    /// The next message, or nullopt at the end of the file. Throws DataError naming the file when
    /// it holds no GRIB message at all, or none in its first max_gap_bytes ("not a GRIB file: no
    /// GRIB message found"), GribError naming the file and the message number for a truncated or
    /// corrupt message (with what is wrong with it).
    std::optional<GribMessage> next();

    /// Like next(), but a field for which `wanted(field)` is false is passed over without an ecCodes
    /// handle (building one is most of the cost of a small message): it counts in messages_read()
    /// and is not returned. The fields are checked on their bytes as next() checks them.
    std::optional<GribMessage> next(const std::function<bool(const GribFieldBytes&)>& wanted);

    /// What next_message does with a field.
    enum class Take {
        skip,    ///< pass it over, as next(wanted) a field it does not want
        bytes,   ///< return it without an ecCodes handle (handle null): its bytes, grid key and packing
        handle,  ///< return it with its ecCodes handle, as next()
    };
    /// Like next(wanted), with a third choice: a field may be returned without a handle, for a
    /// caller that knows what it is from a message like it and reads its values with simple_values.
    /// `take` is asked with messages_read() + 1 the field's message number.
    std::optional<GribMessage> next_message(const std::function<Take(const GribFieldBytes&)>& take);
    /// Builds the ecCodes handle of a message of this file returned without one (Take::bytes), as
    /// next() builds it. Throws GribError naming the file and message when ecCodes cannot read it.
    void open_handle(GribMessage& msg) const;

    /// The longest run of bytes searched for the "GRIB" indicator, at the start of the file and
    /// between messages (1 MiB): /dev/zero or a sparse file ends quickly.
    static constexpr std::uint64_t max_gap_bytes = std::uint64_t{1} << 20;

    /// The values at `index[0..n)` (0-based) of a message of this file with simple packing
    /// (msg.simple), decoded from their bits alone: from the message's bytes, or, for a message
    /// read headers_only, read from the file at their offsets (a few bytes each). False (out
    /// unspecified) when the message is not simple-packed or an index is outside its values.
    /// Throws DataError naming the file and message when the file cannot be read there.
    bool simple_values(const GribMessage& msg, const int* index, std::size_t n, double* out) const;

    /// XXH64 of the file's bytes (16 lower-case hex digits, db::file_content_hash's) when the
    /// reading so far has read every byte of the file, in any steps (stdio's, re-reads after a
    /// seek back): after next() returned nullopt on a file whose messages were all read whole.
    /// Empty when some bytes were never read (a message read headers_only: its packed values
    /// were skipped), for a file that is not a regular file, and for a GribFile in memory.
    std::string content_hash() const;

    /// Number of messages returned so far.
    long messages_read() const noexcept { return m_count; }
    const std::string& path() const noexcept { return m_path; }

private:
    struct FileClose {
        void operator()(std::FILE* f) const noexcept { std::fclose(f); }
    };
    std::string m_path;
    void read_next_message();

    struct HashingReader;
    std::unique_ptr<std::FILE, FileClose> m_file;
    HashingReader* m_reader = nullptr;         ///< m_file's reader (owned by m_file): what it read
    std::optional<std::uint64_t> m_file_size;  ///< a regular file's size
    long m_count = 0;
    bool m_headers_only = false;
    const unsigned char* m_data = nullptr;  ///< the bytes of a GribFile in memory
    std::optional<std::uint64_t> m_size;    ///< their number
    std::deque<GribFieldBytes> m_pending;   ///< fields of the current message not returned yet
    std::uint64_t m_pending_offset = 0;     ///< the byte offset of their message
    bool m_pending_headers_only = false;    ///< they were read headers_only
};

/// True when the file starts with the four bytes "GRIB" (cheap test for files without a GRIB
/// extension during a directory walk). False when it cannot be read.
bool looks_like_grib(const std::filesystem::path& path);

/// True for the GRIB file extensions .grib .grib1 .grib2 .grb (any case).
bool has_grib_extension(const std::filesystem::path& path);

/// The GRIB files of a folder, walked recursively, sorted: the files with a GRIB extension, and
/// the files without an extension that start with "GRIB" (what `bdisp ingest` and `--forecast`
/// read of a folder). The other regular files (README.txt, truth.json, .idx indexes...) go to
/// `others` when it is given, sorted. Throws DataError naming the folder when it cannot be read.
std::vector<std::filesystem::path> grib_files_under(const std::filesystem::path& dir,
                                                    std::vector<std::filesystem::path>* others = nullptr);

/// The note for the files of `dir` that grib_files_under left out, one sentence naming them
/// (the first `max_named`, relative to the folder): "skipped 2 files of the folder D that are not
/// GRIB (a GRIB file has a .grib .grib1 .grib2 or .grb extension, or no extension and GRIB at its
/// start): README.txt, truth.json".
std::string not_grib_note(const std::filesystem::path& dir, const std::vector<std::filesystem::path>& others,
                          std::size_t max_named = 5);

}  // namespace bdisp::ingest
