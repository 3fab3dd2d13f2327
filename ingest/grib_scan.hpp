#pragma once
// Checks of a GRIB message on its bytes, before ecCodes sees it (hostile GRIB, docs/robustness.md), and the splitting
// of multi-field GRIB2 messages into single-field messages. No ecCodes call here: a message that fails is refused with
// a sentence naming what is wrong, and ecCodes never reads it. The layouts checked are WMO FM 92 GRIB edition 2
// (sections 0-8, regulation 92.1.3 on repeated sections) and FM 92 GRIB edition 1 (sections 0-5); docs/robustness.md
// lists every check.

#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <optional>
#include <string>
#include <vector>

namespace bdisp::ingest {

/// A field packed by simple packing without a bitmap (GRIB2 data representation template 5.0 with
/// bitmap indicator 255; GRIB1 grid-point simple packing without BMS): value k is
/// Y = (R + X_k 2^E) 10^-D (WMO FM 92 regulation 92.9.4), X_k the unsigned integer of
/// bits_per_value bits at bit k * bits_per_value after data_offset. Read from the message's bytes
/// (GRIB2 section 5 octets 12-20; GRIB1 BDS octets 5-11 and PDS octets 27-28): no ecCodes.
struct SimplePacking {
    double reference = 0.0;  ///< R: GRIB2 an IEEE 754 single, GRIB1 an IBM single, exactly as a double
    int binary_scale = 0;    ///< E
    int decimal_scale = 0;   ///< D
    unsigned bits_per_value = 0;
    std::uint64_t n_values = 0;
    std::uint64_t data_offset = 0;  ///< byte of the first packed value, from the start of the message
    /// Value k from its packed integer X_k, as ecCodes computes it: (X_k 2^E + R) 10^-D.
    double value(std::uint64_t x) const;
};

/// One field of a GRIB message: a complete single-field GRIB message (or, read with headers_only,
/// its bytes up to its packed values: see RawMessage), and the bytes of its grid definition (GRIB2
/// section 3, GRIB1 GDS; edition first) that identify its geometry.
struct GribFieldBytes {
    std::vector<unsigned char> bytes;
    std::string grid_key;
    std::optional<SimplePacking> simple;  ///< set for simple packing without a bitmap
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

/// The same checks on a message read without its packed values (RawMessage::headers_only):
/// `head` holds its bytes up to the first packed value, `total` is its declared length and
/// `ends_with_7777` says whether its last four bytes are "7777". Only single-field messages of
/// simple packing without a bitmap are read so; the result has one field, whose bytes are `head`.
std::vector<GribFieldBytes> check_message_headers(std::vector<unsigned char> head, std::uint64_t total,
                                                  bool ends_with_7777);

/// A GRIB1 message for ecCodes to read the header keys of a message read headers only (`head`: its
/// bytes up to its first packed value, its BDS's first 11 bytes last). ecCodes' partial handles
/// skip GRIB1's sections 3-5, where gridType is defined, so the message is completed with a BDS of
/// 0 bits per value (a constant field) and 7777: every key of sections 0-2 is the message's, and
/// the values, which this BDS does not hold, are read by bdisp (GribFile::simple_values).
std::vector<unsigned char> grib1_header_message(const std::vector<unsigned char>& head);

/// The reference time of a GRIB message in seconds since 1970-01-01 UTC, from its bytes (`bytes`: the message from
/// its start, at least sections 0 and 1): GRIB2 section 1 octets 13-18 (year, month, day, hour, minute), GRIB1
/// section 1 octets 13-17 (year of century, month, day, hour, minute) and 25 (century: the year is
/// 100 (century - 1) + year of century). It is what ecCodes reads as dataDate and dataTime (seconds dropped): the base
/// time of a forecast, the valid time of an analysis. nullopt when the bytes are too few or the date is not valid.
std::optional<std::int64_t> reference_time_s(const std::vector<unsigned char>& bytes);

/// The level of a message as its bytes code it, for classify_keys: GRIB2 section 4 octets 24-28
/// (scale factor, a sign-and-magnitude octet, and scaled value of the first fixed surface), GRIB1
/// PDS octets 11-12 (the level).
struct CodedLevel {
    /// True when the kind of the message (message_kind, header_template) leaves the level's octets
    /// out, so that the level is this one, not the level of the message the kind's keys were read
    /// from.
    bool masked = false;
    long edition = 2;
    long scale_factor = 0;           ///< GRIB2
    std::uint32_t scaled_value = 0;  ///< GRIB2; GRIB1: the level
};

/// The level a kind of message leaves out (message_kind, header_template), read from GRIB2 section
/// 4 (`section`, its `len` octets): product templates 4.0, 4.1, 4.8 and 4.11 on one pressure or
/// model surface (first fixed surface 100 or 105, second 255), the scale factor and value not
/// missing. nullopt: the level stays in the kind. No concept ecCodes evaluates for those levels
/// depends on the level's value (checked on ecCodes' definitions: only Meteo-France's faLevelName
/// does), save GRIB2's isobaricInhPa/isobaricInPa (MessageKeys::exact_type_of_level).
std::optional<CodedLevel> grib2_kind_level(const unsigned char* section, std::size_t len);
/// The same for a GRIB1 PDS (`pds`, its `len` octets): level types 100, 109 and 210.
std::optional<CodedLevel> grib1_kind_level(const unsigned char* pds, std::size_t len);

/// The header of a single-field message with the values that change from message to message of
/// one product left out, for SiteDecoder's cache of what ecCodes says of each kind of message
/// (docs/ingest.md, "Header templates"). `key`: the discipline and edition, and the bytes of GRIB2
/// sections 1-4 with section 1's octets 13-19 (date and time), section 4's 19-22 (forecastTime)
/// and, where grib2_kind_level allows, 25-28 (the level's scaled value) zeroed, octets 1-11 of
/// section 5 and 1-6 of section 6; or GRIB1's PDS with octets 13-17, 19-20, 25 and 27-28 (date,
/// time, P1, P2, century, D) and, where grib1_kind_level allows, 11-12 (the level) zeroed, its GDS
/// and the BDS flags. What was left out is decoded here: dataDate (YYYYMMDD), dataTime (HHMM), the
/// step in hours (GRIB2 forecastTime; GRIB1 P1, or P1·256 + P2 for time range 10) and the level.
struct HeaderTemplate {
    std::string key;
    long data_date = 0, data_time = 0;
    double step_h = 0.0;
    CodedLevel level;  ///< masked: the key leaves the level out (classify_keys takes it from here)
};

/// The template of a message (its bytes from "GRIB", at least up to its packed values), or nullopt
/// when it is not of the kinds whose left-out values this decodes: GRIB2 product templates 4.0 and
/// 4.1 with the step in hours and simple packing (template 5.0); GRIB1 with the step in hours, time
/// range 0, 1 or 10 and no bitmap; a valid date.
std::optional<HeaderTemplate> header_template(const std::vector<unsigned char>& bytes);

/// What read_raw_message found.
struct RawMessage {
    enum class Status { message, end, no_indicator } status = Status::end;
    /// Status message: the whole message, "GRIB" to "7777"; or, when headers_only, its bytes up to
    /// the first packed value (the data section's values are not read).
    std::vector<unsigned char> bytes;
    std::uint64_t offset = 0;  ///< its byte offset in the stream
    bool headers_only = false;
    std::uint64_t total = 0;      ///< headers_only: the declared length
    bool ends_with_7777 = false;  ///< headers_only: its last four bytes are "7777"
};

/// Reads the next GRIB message from the stream: looks for "GRIB" (followed by edition 1 or 2)
/// within the next `max_gap_bytes` bytes (no_indicator when none is found there, end at the end of
/// the stream) and reads its declared length whole. Throws DataError with one sentence for a
/// message the stream ends inside ("truncated ...") or a declared length beyond max_message_bytes.
/// With `headers_only` and a stream of known size (`stream_size`, or a regular file), a
/// single-field message of simple packing without a bitmap is read only up to its packed values,
/// and its last four bytes; the stream is left after the message. Any other message, or one whose
/// sections do not lead plainly there, is read whole, as without the flag.
RawMessage read_raw_message(std::FILE* f, std::uint64_t max_gap_bytes, bool headers_only = false,
                            std::optional<std::uint64_t> stream_size = std::nullopt);

/// The fields of a message that read_raw_message returned from `f` (`stream_size` as given to it),
/// checked: a message read headers only by check_message_headers, and read again whole (into
/// `raw`) when bdisp does not decode its packing itself after all (an R that is not a normal
/// float, more than 32 bits per value, 0 bits with D != 0); a whole one by check_and_split_message.
/// Throws DataError with the check's sentence.
std::vector<GribFieldBytes> check_raw_message(RawMessage& raw, std::FILE* f, std::optional<std::uint64_t> stream_size);

}  // namespace bdisp::ingest
