#pragma once
// Checks of a GRIB message on its bytes, before ecCodes sees it (hostile GRIB, docs/robustness.md), and the splitting
// of multi-field GRIB2 messages into single-field messages. No ecCodes call here: a message that fails is refused with
// a sentence naming what is wrong, and ecCodes never reads it. The layouts checked are WMO FM 92 GRIB edition 2
// (sections 0-8, regulation 92.1.3 on repeated sections) and FM 92 GRIB edition 1 (sections 0-5); docs/robustness.md
// lists every check.

#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <string>
#include <vector>

namespace bdisp::ingest {

/// One field of a GRIB message: a complete single-field GRIB message, and the bytes of its grid
/// definition (GRIB2 section 3, GRIB1 GDS; edition first) that identify its geometry.
struct GribFieldBytes {
    std::vector<unsigned char> bytes;
    std::string grid_key;
};

/// The largest message bdisp reads (bytes) and the most data points a field may declare.
inline constexpr std::uint64_t max_message_bytes = std::uint64_t{1} << 31;
inline constexpr std::uint64_t max_data_points = std::uint64_t{1} << 28;

/// Checks the bytes of one whole GRIB message (edition 1 or 2, from "GRIB" to "7777"):
/// the indicator, the declared total length against the bytes given, section lengths that add up
/// and stay inside the message, the end section 7777 exactly at the declared end, the declared
/// number of points against the grid dimensions (and the rows of a reduced grid), the number of
/// values, the bits per value (0..64) and, for simple packing and bitmaps, the data bytes they
/// need. A GRIB2 message whose sections 2-7, 3-7 or 4-7 repeat is split into one message per
/// field (a bitmap "previously defined" (254) replaced by that bitmap), as ecCodes' multi-field
/// mode reads them. Throws DataError with one sentence (no file name: the caller adds it).
std::vector<GribFieldBytes> check_and_split_message(std::vector<unsigned char> message);

/// The total length of the GRIB1 message starting at d (n bytes available), decoding ECMWF's
/// large-message convention when its flag is set (then the sections up to the BDS must be among
/// the n bytes). Throws DataError when they are not.
std::uint64_t grib1_total_length(const unsigned char* d, std::size_t n);

/// What read_raw_message found.
struct RawMessage {
    enum class Status { message, end, no_indicator } status = Status::end;
    std::vector<unsigned char> bytes;  ///< status message: the whole message, "GRIB" to "7777"
    std::uint64_t offset = 0;          ///< its byte offset in the stream
};

/// Reads the next GRIB message from the stream: looks for "GRIB" (followed by edition 1 or 2)
/// within the next `max_gap_bytes` bytes (no_indicator when none is found there, end at the end of
/// the stream) and reads its declared length whole. Throws DataError with one sentence for a
/// message the stream ends inside ("truncated ...") or a declared length beyond max_message_bytes.
RawMessage read_raw_message(std::FILE* f, std::uint64_t max_gap_bytes);

}  // namespace bdisp::ingest
