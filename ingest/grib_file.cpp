#include "ingest/grib_file.hpp"

#include "core/files.hpp"
#include "core/xxh64.hpp"
#include "ingest/eccodes_log.hpp"
#include "ingest/grib_scan.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <cstring>
#include <fstream>
#include <span>
#include <vector>

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

namespace bdisp::ingest {

// The reader under a GribFile's FILE* (fopencookie): reads with pread at its own position and
// hashes the bytes it reads that extend the run of bytes read from the start of the file, so that
// a file read whole, by whatever steps and re-reads, has its content hash without a second read.
// This reader holds the last block it read (block_bytes): read_raw_message seeks between a message's
// header and its tail, and glibc's FILE* over a cookie discards its buffer on every seek and reads it
// again, which read the demo archive's 600-byte messages 8 KiB at a time, 13 times over, one pread each
// (docs/ingest.md, "Reading a file"). Unbuffered, its fread takes the bytes one call at a time.
struct GribFile::HashingReader {
    static constexpr std::size_t block_bytes = std::size_t{64} << 10;
    static constexpr std::size_t stdio_buffer_bytes = 2048;
    int fd = -1;
    off64_t pos = 0;
    std::uint64_t hashed_to = 0;  // bytes [0, hashed_to) were read and hashed, in order
    Xxh64 hash;
    std::vector<char> block;  // the file's bytes [block_at, block_at + block.size())
    off64_t block_at = 0;

    // Up to n bytes at pos: from the block, or straight into buf for a read as long as a block, or
    // from a new block read at pos.
    ssize_t fetch(char* buf, size_t n) {
        const off64_t block_end = block_at + static_cast<off64_t>(block.size());
        if (pos < block_at || pos >= block_end) {
            if (n >= block_bytes) return ::pread(fd, buf, n, pos);
            block.resize(block_bytes);
            const ssize_t got = ::pread(fd, block.data(), block_bytes, pos);
            block.resize(got > 0 ? static_cast<std::size_t>(got) : 0);
            block_at = pos;
            if (got <= 0) return got;
        }
        const auto offset = static_cast<std::size_t>(pos - block_at);
        const std::size_t k = std::min(n, block.size() - offset);
        std::memcpy(buf, block.data() + offset, k);
        return static_cast<ssize_t>(k);
    }

    static ssize_t read(void* cookie, char* buf, size_t n) {
        auto* r = static_cast<HashingReader*>(cookie);
        const ssize_t got = r->fetch(buf, n);
        if (got <= 0) return got;
        const auto from = static_cast<std::uint64_t>(r->pos), to = from + static_cast<std::uint64_t>(got);
        if (from <= r->hashed_to && r->hashed_to < to) {
            r->hash.update(std::as_bytes(std::span<const char>(buf + (r->hashed_to - from), to - r->hashed_to)));
            r->hashed_to = to;
        }
        r->pos += got;
        return got;
    }
    static int seek(void* cookie, off64_t* offset, int whence) {
        auto* r = static_cast<HashingReader*>(cookie);
        off64_t base = 0;
        if (whence == SEEK_CUR) {
            base = r->pos;
        } else if (whence == SEEK_END) {
            struct stat st {};
            if (::fstat(r->fd, &st) != 0) return -1;
            base = st.st_size;
        }
        if (*offset < -base) {
            errno = EINVAL;
            return -1;
        }
        r->pos = base + *offset;
        *offset = r->pos;
        return 0;
    }
    static int close(void* cookie) {
        auto* r = static_cast<HashingReader*>(cookie);
        const int rc = ::close(r->fd);
        delete r;
        return rc;
    }
};

GribFile::GribFile(const std::filesystem::path& path, bool headers_only)
    : m_path(path.string()), m_headers_only(headers_only) {
    install_eccodes_log();
    clear_eccodes_log();  // what ecCodes said about the previous file is not about this one
    std::error_code ec;
    if (std::filesystem::is_directory(path, ec))
        throw DataError("cannot read GRIB file " + m_path + ": it is a directory");
    const int fd = ::open(m_path.c_str(), O_RDONLY | O_CLOEXEC);
    if (fd < 0) throw DataError("cannot open GRIB file " + m_path + ": " + std::strerror(errno));
    struct stat st {};
    if (::fstat(fd, &st) == 0 && S_ISREG(st.st_mode)) m_file_size = static_cast<std::uint64_t>(st.st_size);
    auto reader = std::make_unique<HashingReader>();
    reader->fd = fd;
    const cookie_io_functions_t io{HashingReader::read, nullptr, HashingReader::seek, HashingReader::close};
    m_file.reset(::fopencookie(reader.get(), "rb", io));
    if (!m_file) {
        const int err = errno;
        ::close(fd);
        throw DataError("cannot open GRIB file " + m_path + ": " + std::strerror(err));
    }
    // A small buffer: every seek discards it (see HashingReader) and refills it from the reader's block.
    std::setvbuf(m_file.get(), nullptr, _IOFBF, HashingReader::stdio_buffer_bytes);
    m_reader = reader.release();  // m_file's close deletes it
}

std::string GribFile::content_hash() const {
    if (!m_reader || !m_file_size || m_reader->hashed_to != *m_file_size) return {};
    return fmt::format("{:016x}", m_reader->hash.digest());
}

GribFile::GribFile(const unsigned char* data, std::size_t size, std::string name, bool headers_only)
    : m_path(std::move(name)), m_headers_only(headers_only), m_data(data), m_size(size) {
    // fmemopen refuses 0 bytes; the sentence is next()'s for an empty file.
    if (size == 0) throw DataError(m_path + " is not a GRIB file: no GRIB message found in it");
    m_file.reset(::fmemopen(const_cast<unsigned char*>(data), size, "rb"));
    if (!m_file) throw DataError("cannot read the GRIB bytes of " + m_path + ": " + std::strerror(errno));
}

GribFile::~GribFile() = default;

void GribFile::read_next_message() {
    const long index = m_count + 1;
    RawMessage raw;
    try {
        raw = read_raw_message(m_file.get(), max_gap_bytes, m_headers_only, m_size ? m_size : m_file_size);
    } catch (const DataError& e) {
        const std::string what = e.what();
        throw GribError(fmt::format("{}, message {}: {}", m_path, index, what), 0, m_path, index, {});
    }
    if (raw.status == RawMessage::Status::end) {
        if (m_count == 0) throw DataError(m_path + " is not a GRIB file: no GRIB message found in it");
        return;
    }
    if (raw.status == RawMessage::Status::no_indicator) {
        if (m_count == 0)
            throw DataError(fmt::format("{} is not a GRIB file: no GRIB message found in its first {} MiB", m_path,
                                        max_gap_bytes >> 20));
        throw GribError(fmt::format("{}: no GRIB message found in the {} MiB after message {}; the rest of the file "
                                    "is not read",
                                    m_path, max_gap_bytes >> 20, m_count),
                        0, m_path, index, {});
    }
    try {
        std::vector<GribFieldBytes> fields = check_raw_message(raw, m_file.get(), m_size ? m_size : m_file_size);
        m_pending_offset = raw.offset;
        m_pending_headers_only = raw.headers_only;
        for (auto& f : fields) m_pending.push_back(std::move(f));
    } catch (const DataError& e) {
        const std::string what = e.what();
        throw GribError(fmt::format("{}, message {} (at byte {}) is corrupt: {}", m_path, index, raw.offset + 1, what),
                        0, m_path, index, {});
    }
}

std::optional<GribMessage> GribFile::next() { return next({}); }

std::optional<GribMessage> GribFile::next(const std::function<bool(const GribFieldBytes&)>& wanted) {
    if (!wanted) return next_message({});
    return next_message([&wanted](const GribFieldBytes& field) { return wanted(field) ? Take::handle : Take::skip; });
}

std::optional<GribMessage> GribFile::next_message(const std::function<Take(const GribFieldBytes&)>& take) {
    GribFieldBytes field;
    Take what = Take::handle;
    for (;;) {
        if (m_pending.empty()) read_next_message();
        if (m_pending.empty()) return std::nullopt;
        field = std::move(m_pending.front());
        m_pending.pop_front();
        what = take ? take(field) : Take::handle;
        if (what != Take::skip) break;
        ++m_count;
    }
    const long index = m_count + 1;
    GribMessage msg;
    msg.bytes = std::move(field.bytes);
    msg.grid_key = std::move(field.grid_key);
    msg.index = index;
    msg.simple = field.simple;
    msg.offset = m_pending_offset;
    msg.headers_only = m_pending_headers_only;
    m_count = index;
    if (what == Take::handle) open_handle(msg);
    return msg;
}

void GribFile::open_handle(GribMessage& msg) const {
    if (msg.handle) return;
    // The handle reads the bytes the message owns (declared before it, so they outlive it) and
    // never frees them: one owner for each allocation.
    // A message read headers only: GRIB2 through ecCodes' partial handle of its bytes, GRIB1 through
    // a message of its header sections (grib1_header_message: GRIB1 partial handles have no gridType).
    if (msg.headers_only && msg.bytes[7] == 1) msg.bytes = grib1_header_message(msg.bytes);
    msg.handle.reset(msg.headers_only && msg.bytes[7] == 2
                         ? codes_handle_new_from_partial_message(nullptr, msg.bytes.data(), msg.bytes.size())
                         : codes_handle_new_from_message(nullptr, msg.bytes.data(), msg.bytes.size()));
    if (!msg.handle)
        throw GribError(fmt::format("{}, message {}: ecCodes cannot read it", m_path, msg.index), CODES_INVALID_MESSAGE,
                        m_path, msg.index, {});
}

bool GribFile::simple_values(const GribMessage& msg, const int* index, std::size_t n, double* out) const {
    if (!msg.simple) return false;
    const SimplePacking& p = *msg.simple;
    const unsigned bpv = p.bits_per_value;
    if (bpv > 32) return false;
    for (std::size_t k = 0; k < n; ++k) {
        if (index[k] < 0 || static_cast<std::uint64_t>(index[k]) >= p.n_values) return false;
        if (bpv == 0) {  // a constant field (D = 0): R
            out[k] = p.value(0);
            continue;
        }
        // X, the bpv-bit big-endian unsigned integer at bit index * bpv of the packed values.
        const std::uint64_t bit = static_cast<std::uint64_t>(index[k]) * bpv;
        const auto skip = static_cast<unsigned>(bit & 7U);
        const unsigned n_bytes = (skip + bpv + 7) / 8;  // at most 5
        unsigned char buf[8];
        const std::uint64_t at = p.data_offset + (bit >> 3);  // from the start of the message
        if (!msg.headers_only) {
            if (at + n_bytes > msg.bytes.size()) return false;
            std::memcpy(buf, msg.bytes.data() + at, n_bytes);
        } else if (m_data != nullptr) {
            if (msg.offset + at + n_bytes > *m_size) return false;
            std::memcpy(buf, m_data + msg.offset + at, n_bytes);
        } else {
            const ssize_t got = ::pread(m_reader->fd, buf, n_bytes, static_cast<off_t>(msg.offset + at));
            if (got != static_cast<ssize_t>(n_bytes))
                throw DataError(fmt::format("{}, message {}: cannot read its value {} at byte {}{}", m_path, msg.index,
                                            index[k], msg.offset + at + 1,
                                            got < 0 ? std::string(": ") + std::strerror(errno) : std::string()));
        }
        std::uint64_t acc = 0;
        for (unsigned i = 0; i < n_bytes; ++i) acc = (acc << 8) | buf[i];
        const std::uint64_t x = (acc >> (n_bytes * 8 - skip - bpv)) & ((std::uint64_t{1} << bpv) - 1);
        out[k] = p.value(x);
    }
    return true;
}

bool looks_like_grib(const std::filesystem::path& path) {
    std::ifstream in(path, std::ios::binary);
    char magic[4] = {};
    if (!in.read(magic, 4)) return false;
    return std::memcmp(magic, "GRIB", 4) == 0;
}

bool has_grib_extension(const std::filesystem::path& path) {
    std::string ext = path.extension().string();
    std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return std::tolower(c); });
    return ext == ".grib" || ext == ".grib1" || ext == ".grib2" || ext == ".grb";
}

std::vector<std::filesystem::path> grib_files_under(const std::filesystem::path& dir,
                                                    std::vector<std::filesystem::path>* others) {
    std::vector<std::filesystem::path> out;
    // Sorted; an unreadable subfolder is a DataError naming it, not a silent skip:
    // a forecast folder with a locked subfolder would fly on part of the run).
    for (const std::filesystem::path& p : regular_files_under(dir))
        if (has_grib_extension(p) || (!p.has_extension() && looks_like_grib(p)))
            out.push_back(p);
        else if (others)
            others->push_back(p);
    return out;
}

std::string not_grib_note(const std::filesystem::path& dir, const std::vector<std::filesystem::path>& others,
                          std::size_t max_named) {
    std::string names;
    for (std::size_t i = 0; i < others.size() && i < max_named; ++i)
        names += (i ? ", " : "") + others[i].lexically_relative(dir).string();
    if (others.size() > max_named) names += fmt::format(" and {} more", others.size() - max_named);
    return fmt::format(
        "skipped {} file{} of the folder {} that {} not GRIB (a GRIB file has a .grib .grib1 .grib2 or "
        ".grb extension, or no extension and GRIB at its start): {}",
        others.size(), others.size() == 1 ? "" : "s", dir.string(), others.size() == 1 ? "is" : "are", names);
}

}  // namespace bdisp::ingest
