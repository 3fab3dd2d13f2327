// libFuzzer target: bdisp's reading of GRIB bytes alone (ingest/grib_scan: no ecCodes call), fast
// enough for millions of inputs: the indicator search, the declared lengths, every check before
// ecCodes, the multi-field split, the headers-only reading of simple packing and the
// GRIB1 header message. The input is read as a stream twice, whole and headers only, and the two
// readings must agree message by message (the same errors, fields, grid keys and simple packing;
// a headers-only field's bytes a prefix of the whole one's): a difference aborts, as a crash or a
// sanitizer report does. Expected failures are bdisp::Error. docs/robustness.md.

#include "core/error.hpp"
#include "ingest/grib_scan.hpp"

#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <vector>

namespace {

using namespace bdisp::ingest;

struct Reading {
    std::string error;  // the sentence of a message that failed (the reading stops there)
    std::vector<std::uint64_t> offsets;
    std::vector<GribFieldBytes> fields;
};

Reading read_all(const std::uint8_t* data, std::size_t size, bool headers_only) {
    Reading r;
    std::FILE* f = ::fmemopen(const_cast<std::uint8_t*>(data), size, "rb");
    if (f == nullptr) return r;
    try {
        for (int k = 0; k < 64; ++k) {
            RawMessage raw = read_raw_message(f, 4096, headers_only, size);
            if (raw.status != RawMessage::Status::message) break;
            const std::uint64_t offset = raw.offset;
            for (auto& field : check_raw_message(raw, f, size)) {
                // Only the pure-byte work of a GRIB1 header message (its ecCodes handle is not made here).
                if (headers_only && raw.headers_only && field.bytes.size() > 7 && field.bytes[7] == 1)
                    (void)grib1_header_message(field.bytes);
                r.offsets.push_back(offset);
                r.fields.push_back(std::move(field));
            }
        }
    } catch (const bdisp::Error& e) {
        r.error = e.what();
    }
    std::fclose(f);
    return r;
}

bool same(const std::optional<SimplePacking>& a, const std::optional<SimplePacking>& b) {
    if (a.has_value() != b.has_value()) return false;
    if (!a) return true;
    return std::memcmp(&a->reference, &b->reference, sizeof(double)) == 0 && a->binary_scale == b->binary_scale &&
           a->decimal_scale == b->decimal_scale && a->bits_per_value == b->bits_per_value &&
           a->n_values == b->n_values && a->data_offset == b->data_offset;
}

[[noreturn]] void disagree(const char* what, std::size_t k) {
    std::fprintf(stderr, "fuzz_scan: the whole and headers-only readings disagree on %s (field %zu)\n", what, k);
    std::abort();
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    if (size == 0) return 0;
    try {
        (void)check_and_split_message(std::vector<unsigned char>(data, data + size));
    } catch (const bdisp::Error&) {
    }
    const Reading whole = read_all(data, size, false);
    const Reading heads = read_all(data, size, true);
    if (whole.error != heads.error) disagree("the error", whole.fields.size());
    if (whole.fields.size() != heads.fields.size()) disagree("the number of fields", whole.fields.size());
    for (std::size_t k = 0; k < whole.fields.size(); ++k) {
        const GribFieldBytes &a = whole.fields[k], &b = heads.fields[k];
        if (whole.offsets[k] != heads.offsets[k]) disagree("the offset", k);
        if (a.grid_key != b.grid_key) disagree("the grid key", k);
        if (!same(a.simple, b.simple)) disagree("the simple packing", k);
        if (b.bytes.size() > a.bytes.size() || std::memcmp(a.bytes.data(), b.bytes.data(), b.bytes.size()) != 0)
            disagree("the bytes", k);
    }
    return 0;
}
