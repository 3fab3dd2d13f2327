#include "tests/ingest/fixtures.hpp"

#include <gtest/gtest.h>

#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <sstream>
#include <stdexcept>

namespace bdisp::test {

ingest::CodesHandle make_message(const std::string& sample, const std::vector<KeyValue>& keys) {
    ingest::CodesHandle h(codes_grib_handle_new_from_samples(nullptr, sample.c_str()));
    if (!h) throw std::runtime_error("no ecCodes sample " + sample);
    for (const auto& [key, value] : keys) {
        int rc = 0;
        if (auto* l = std::get_if<long>(&value))
            rc = codes_set_long(h.get(), key.c_str(), *l);
        else if (auto* d = std::get_if<double>(&value))
            rc = codes_set_double(h.get(), key.c_str(), *d);
        else {
            const auto& s = std::get<std::string>(value);
            size_t len = s.size();
            rc = codes_set_string(h.get(), key.c_str(), s.c_str(), &len);
        }
        ingest::check(rc, "fixture: cannot set key", sample, 0, key);
    }
    return h;
}

std::vector<std::pair<double, double>> grid_points(codes_handle* h) {
    int rc = 0;
    ingest::CodesIterator it(codes_grib_iterator_new(h, 0, &rc));
    ingest::check(rc, "fixture: iterator");
    std::vector<std::pair<double, double>> pts;
    double lat = 0, lon = 0, v = 0;
    while (codes_grib_iterator_next(it.get(), &lat, &lon, &v)) pts.emplace_back(lat, lon);
    return pts;
}

void fill_values(codes_handle* h, const std::function<double(double, double)>& f) {
    // The iterator needs a values array of the grid's size: set zeros first (after a change of Ni, Nj).
    long n = 0, ni = 0, nj = 0;
    int err = 0;
    const bool ni_missing = codes_is_missing(h, "Ni", &err) != 0 || err != 0;
    if (!ni_missing && codes_get_long(h, "Ni", &ni) == CODES_SUCCESS && codes_get_long(h, "Nj", &nj) == CODES_SUCCESS)
        n = ni * nj;
    else
        ingest::check(codes_get_long(h, "numberOfPoints", &n), "fixture: numberOfPoints");
    std::vector<double> zeros(static_cast<std::size_t>(n), 0.0);
    ingest::check(codes_set_double_array(h, "values", zeros.data(), zeros.size()), "fixture: set zeros");
    const auto pts = grid_points(h);
    std::vector<double> values;
    values.reserve(pts.size());
    for (const auto& [lat, lon] : pts) values.push_back(f(lat, lon));
    ingest::check(codes_set_double_array(h, "values", values.data(), values.size()), "fixture: set values");
}

void append_message(const std::filesystem::path& path, codes_handle* h) {
    const void* buf = nullptr;
    size_t size = 0;
    ingest::check(codes_get_message(h, &buf, &size), "fixture: get message");
    std::ofstream out(path, std::ios::binary | std::ios::app);
    out.write(static_cast<const char*>(buf), static_cast<std::streamsize>(size));
    if (!out) throw std::runtime_error("fixture: cannot write " + path.string());
}

void write_text(const std::filesystem::path& path, const std::string& text) {
    std::ofstream out(path, std::ios::binary);
    out << text;
}

std::filesystem::path realdata_dir() {
    if (const char* env = std::getenv("BDISP_REALDATA"); env && *env) return env;
    return BDISP_REALDATA_DIR;
}

std::filesystem::path realdata(const std::string& name) { return realdata_dir() / name; }

std::string run_command(const std::string& command) {
    std::FILE* p = popen(command.c_str(), "r");
    if (!p) throw std::runtime_error("popen failed: " + command);
    std::string out;
    char buf[4096];
    size_t n = 0;
    while ((n = std::fread(buf, 1, sizeof buf, p)) > 0) out.append(buf, n);
    const int status = pclose(p);
    if (status != 0)  // with what it printed, so that a failure seen once can be read
        throw std::runtime_error("command failed (status " + std::to_string(status) + "): " + command + "\n" +
                                 out.substr(0, 4000));
    return out;
}

std::vector<double> grib_get_nearest(const std::filesystem::path& file, double lat, double lon) {
    std::ostringstream cmd;
    cmd.precision(10);
    cmd << "grib_get -F %.15e -l " << lat << "," << lon << ",1 '" << file.string() << "'";
    std::istringstream in(run_command(cmd.str()));
    std::vector<double> values;
    double v = 0;
    while (in >> v) values.push_back(v);
    return values;
}

std::vector<unsigned char> message_bytes(codes_handle* h) {
    const void* p = nullptr;
    size_t n = 0;
    EXPECT_EQ(codes_get_message(h, &p, &n), CODES_SUCCESS);
    const auto* b = static_cast<const unsigned char*>(p);
    return std::vector<unsigned char>(b, b + n);
}

long long_key(codes_handle* h, const char* key) {
    long v = 0;
    EXPECT_EQ(codes_get_long(h, key, &v), CODES_SUCCESS) << key;
    return v;
}

void put_be(std::vector<unsigned char>& m, std::size_t at, std::uint64_t v, int n) {
    for (int i = n - 1; i >= 0; --i, v >>= 8)
        m[at + static_cast<std::size_t>(i)] = static_cast<unsigned char>(v & 0xFF);
}

void append_bytes(const std::filesystem::path& path, const std::vector<unsigned char>& bytes) {
    std::ofstream out(path, std::ios::binary | std::ios::app);
    out.write(reinterpret_cast<const char*>(bytes.data()), static_cast<std::streamsize>(bytes.size()));
    if (!out) throw std::runtime_error("cannot write " + path.string());
}

}  // namespace bdisp::test
