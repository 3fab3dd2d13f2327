#pragma once
// GRIB fixtures for the ingest tests, built from ecCodes samples with values set by formula so
// that the truth is analytic.

#include "ingest/codes.hpp"
#include "tests/db/temp_dir.hpp"  // TempDir (shared with the catalog tests)

#include <cstdint>
#include <filesystem>
#include <functional>
#include <string>
#include <utility>
#include <variant>
#include <vector>

namespace bdisp::test {

using KeyValue = std::pair<std::string, std::variant<long, double, std::string>>;

/// A handle from an ecCodes sample (e.g. "regular_ll_pl_grib2") with the keys set in order.
ingest::CodesHandle make_message(const std::string& sample, const std::vector<KeyValue>& keys);

/// Sets every value of the field from f(lat_deg, lon_deg), lon as the grid's iterator gives it.
void fill_values(codes_handle* h, const std::function<double(double, double)>& f);

/// Grid point coordinates (lat, lon) in value order, from the ecCodes iterator.
std::vector<std::pair<double, double>> grid_points(codes_handle* h);

/// Appends the message to the file (created when absent).
void append_message(const std::filesystem::path& path, codes_handle* h);

/// The bytes of the message (a copy).
std::vector<unsigned char> message_bytes(codes_handle* h);

/// A long key of the message (fails the test when it cannot be read).
long long_key(codes_handle* h, const char* key);

/// Writes v big-endian into n bytes of m at `at` (GRIB's integers), to corrupt a message.
void put_be(std::vector<unsigned char>& m, std::size_t at, std::uint64_t v, int n);

/// Appends the bytes to the file (created when absent).
void append_bytes(const std::filesystem::path& path, const std::vector<unsigned char>& bytes);

/// Writes the text to a file.
void write_text(const std::filesystem::path& path, const std::string& text);

/// Where the real GRIB files are (env BDISP_REALDATA, else BDISP_REALDATA_DIR), and a file there.
std::filesystem::path realdata_dir();
std::filesystem::path realdata(const std::string& name);

/// Runs a shell command and returns its stdout; throws when it fails.
std::string run_command(const std::string& command);

/// The values `grib_get -F %.15e -l LAT,LON,1 FILE` prints, one per message.
std::vector<double> grib_get_nearest(const std::filesystem::path& file, double lat, double lon);

}  // namespace bdisp::test
