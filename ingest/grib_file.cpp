#include "ingest/grib_file.hpp"

#include "core/files.hpp"
#include "ingest/eccodes_log.hpp"
#include "ingest/grib_scan.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <cstring>
#include <fstream>

namespace bdisp::ingest {

GribFile::GribFile(const std::filesystem::path& path) : m_path(path.string()) {
    install_eccodes_log();
    clear_eccodes_log();  // what ecCodes said about the previous file is not about this one
    std::error_code ec;
    if (std::filesystem::is_directory(path, ec))
        throw DataError("cannot read GRIB file " + m_path + ": it is a directory");
    m_file.reset(std::fopen(m_path.c_str(), "rb"));
    if (!m_file) throw DataError("cannot open GRIB file " + m_path + ": " + std::strerror(errno));
}

GribFile::GribFile(const unsigned char* data, std::size_t size, std::string name) : m_path(std::move(name)) {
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
        raw = read_raw_message(m_file.get(), max_gap_bytes);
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
        for (auto& f : check_and_split_message(std::move(raw.bytes))) m_pending.push_back(std::move(f));
    } catch (const DataError& e) {
        const std::string what = e.what();
        throw GribError(fmt::format("{}, message {} (at byte {}) is corrupt: {}", m_path, index, raw.offset + 1, what),
                        0, m_path, index, {});
    }
}

std::optional<GribMessage> GribFile::next() {
    if (m_pending.empty()) read_next_message();
    if (m_pending.empty()) return std::nullopt;
    GribFieldBytes field = std::move(m_pending.front());
    m_pending.pop_front();
    const long index = m_count + 1;
    GribMessage msg;
    msg.bytes = std::move(field.bytes);
    msg.grid_key = std::move(field.grid_key);
    msg.index = index;
    // The handle reads the bytes the message owns (declared before it, so they outlive it) and
    // never frees them: one owner for each allocation.
    msg.handle.reset(codes_handle_new_from_message(nullptr, msg.bytes.data(), msg.bytes.size()));
    if (!msg.handle)
        throw GribError(fmt::format("{}, message {}: ecCodes cannot read it", m_path, index), CODES_INVALID_MESSAGE,
                        m_path, index, {});
    m_count = index;
    return msg;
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
