#include "ingest/grib_file.hpp"

#include "ingest/eccodes_log.hpp"
#include "ingest/grib_scan.hpp"

#include <fmt/format.h>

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

}  // namespace bdisp::ingest
