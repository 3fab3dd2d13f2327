#include "ingest/grib_scan.hpp"

#include "core/datetime.hpp"
#include "core/error.hpp"

#include <fmt/format.h>

#include <sys/stat.h>

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstring>
#include <optional>
#include <utility>

namespace bdisp::ingest {

namespace {

using Bytes = std::vector<unsigned char>;

std::uint64_t be(const unsigned char* p, int n) {
    std::uint64_t v = 0;
    for (int i = 0; i < n; ++i) v = (v << 8) | p[i];
    return v;
}

[[noreturn]] void bad(const std::string& what) { throw DataError(what); }

// A 16-bit sign-and-magnitude integer (GRIB's signed numbers: the first bit is the sign).
int signed16(const unsigned char* p) {
    const auto v = static_cast<int>(be(p, 2));
    return (v & 0x8000) != 0 ? -(v & 0x7FFF) : v;
}

// The bytes [at, at + n) must be among the `present` bytes read (a message read without its
// packed values holds its sections up to them).
void need(std::size_t at, std::size_t n, std::size_t present) {
    if (at + n > present) bad(fmt::format("its bytes {}..{} were not read", at + 1, at + n));
}

// R of GRIB2 simple packing: an IEEE 754 single (big-endian), as ecCodes' grib_long_to_ieee reads
// it; nullopt for a subnormal, infinite or NaN R (left to ecCodes).
std::optional<double> ieee_single(const unsigned char* p) {
    const std::uint64_t x = be(p, 4);
    const auto c = static_cast<int>((x >> 23) & 0xFF);
    const std::uint64_t m = x & 0x7FFFFF;
    if (c == 0 && m == 0) return 0.0;
    if (c == 0 || c == 255) return std::nullopt;
    const double v = std::ldexp(static_cast<double>(m | 0x800000), c - 150);
    return (x & 0x80000000U) != 0 ? -v : v;
}

// R of GRIB1: an IBM single (sign, 7-bit base-16 exponent excess 64, 24-bit fraction), as
// ecCodes' grib_long_to_ibm reads it: m 16^(c - 70), and 0 for c = 0 and m <= 1.
double ibm_single(const unsigned char* p) {
    const std::uint64_t x = be(p, 4);
    const auto c = static_cast<int>((x >> 24) & 0x7F);
    const std::uint64_t m = x & 0xFFFFFF;
    if (c == 0 && m <= 1) return 0.0;
    const double v = std::ldexp(static_cast<double>(m), 4 * (c - 70));
    return (x & 0x80000000U) != 0 ? -v : v;
}

constexpr std::uint32_t missing32 = 0xFFFFFFFFU;
constexpr unsigned max_bits_per_value = 64;

// Byte ranges [begin, begin + size) inside the message.
struct Range {
    std::size_t begin = 0, size = 0;
};

void check_bits_per_value(unsigned bpv) {
    if (bpv > max_bits_per_value) bad(fmt::format("its bits per value {} is outside 0..{}", bpv, max_bits_per_value));
}

void check_points(std::uint64_t points) {
    if (points == 0) bad("its grid declares 0 data points");
    if (points > max_data_points)
        bad(fmt::format("its grid declares {} data points, more than the {} bdisp decodes", points, max_data_points));
}

// ---------------------------------------------------------------------------------------------
// GRIB2. Section layout (1-based octets): 1-4 length, 5 number. Section 3: 7-10 number of data
// points, 11 octets per number of the optional list, 12 its interpretation, 13-14 template; in
// templates 3.0-3.3, 3.10, 3.20, 3.30, 3.31, 3.40-3.43: 31-34 Ni (Nx), 35-38 Nj (Ny). Section 5:
// 6-9 number of values, 10-11 template, 20 bits per value (templates 5.0-5.3, 5.40-5.42, 5.50,
// 5.51, 5.61). Section 6: 6 bitmap indicator (0 follows, 254 previously defined, 255 none).

struct Grib2Grid {
    std::uint64_t points = 0;
};

bool grid_template_has_nij(std::uint64_t t) {
    switch (t) {
        case 0:
        case 1:
        case 2:
        case 3:
        case 10:
        case 20:
        case 30:
        case 31:
        case 40:
        case 41:
        case 42:
        case 43:
            return true;
        default:
            return false;
    }
}

Grib2Grid check_grib2_section3(const unsigned char* s, std::size_t len) {
    if (len < 14) bad(fmt::format("its section 3 is {} bytes long, shorter than the 14 of its fixed part", len));
    Grib2Grid g;
    g.points = be(s + 6, 4);
    check_points(g.points);
    const unsigned list_octets = s[10];
    const unsigned list_meaning = s[11];
    const std::uint64_t templ = be(s + 12, 2);
    if (!grid_template_has_nij(templ)) return g;
    if (len < 38)
        bad(fmt::format("its section 3 (grid template 3.{}) is {} bytes long, too short for Ni and Nj", templ, len));
    const std::uint64_t ni = be(s + 30, 4), nj = be(s + 34, 4);
    if (ni != missing32 && nj != missing32) {
        if (ni * nj != g.points)
            bad(fmt::format("it declares {} data points but its grid is {} x {} = {} points", g.points, ni, nj,
                            ni * nj));
        return g;
    }
    // Reduced grids (Ni missing): the points per row follow the template (72 octets for 3.0 and 3.40).
    if ((templ == 0 || templ == 40) && list_octets > 0 && list_meaning == 1 && len >= 72) {
        const std::size_t list_bytes = len - 72;
        if (list_bytes % list_octets != 0 || list_bytes == 0)
            bad(
                fmt::format("its reduced grid's list of points per row ({} bytes) is not a whole number of {}-byte "
                            "entries",
                            list_bytes, list_octets));
        const std::size_t n_rows = list_bytes / list_octets;
        if (nj != missing32 && nj != n_rows)
            bad(fmt::format("its reduced grid declares Nj = {} rows but lists {} rows", nj, n_rows));
        std::uint64_t sum = 0;
        for (std::size_t r = 0; r < n_rows; ++r) sum += be(s + 72 + r * list_octets, static_cast<int>(list_octets));
        if (sum != g.points)
            bad(fmt::format("it declares {} data points but the rows of its reduced grid hold {}", g.points, sum));
    }
    return g;
}

struct Grib2Packing {
    std::uint64_t n_values = 0;
    std::uint64_t templ = 0;
    std::optional<unsigned> bpv;
};

Grib2Packing check_grib2_section5(const unsigned char* s, std::size_t len, std::uint64_t points) {
    if (len < 11) bad(fmt::format("its section 5 is {} bytes long, shorter than the 11 of its fixed part", len));
    Grib2Packing p;
    p.n_values = be(s + 5, 4);
    p.templ = be(s + 9, 2);
    if (p.n_values > points) bad(fmt::format("it declares {} values for a grid of {} points", p.n_values, points));
    switch (p.templ) {
        case 0:
        case 1:
        case 2:
        case 3:
        case 40:
        case 41:
        case 42:
        case 50:
        case 51:
        case 61:
            if (len < 20)
                bad(fmt::format("its section 5 (template 5.{}) is {} bytes long, too short for its bits per value",
                                p.templ, len));
            p.bpv = s[19];
            check_bits_per_value(*p.bpv);
            break;
        default:
            break;
    }
    return p;
}

struct Grib2Sections {
    std::optional<Range> s2, s3, s4, s5, s6, s7;
};

Bytes build_grib2_field(const Bytes& m, const Grib2Sections& f, const Range& s1, const Range& bitmap6) {
    Bytes out;
    std::uint64_t total =
        16 + s1.size + (f.s2 ? f.s2->size : 0) + f.s3->size + f.s4->size + f.s5->size + bitmap6.size + f.s7->size + 4;
    out.reserve(total);
    out.insert(out.end(), m.begin(), m.begin() + 8);
    for (int i = 7; i >= 0; --i) out.push_back(static_cast<unsigned char>((total >> (8 * i)) & 0xFF));
    auto add = [&](const Range& r) {
        out.insert(out.end(), m.begin() + static_cast<std::ptrdiff_t>(r.begin),
                   m.begin() + static_cast<std::ptrdiff_t>(r.begin + r.size));
    };
    add(s1);
    if (f.s2) add(*f.s2);
    add(*f.s3);
    add(*f.s4);
    add(*f.s5);
    add(bitmap6);
    add(*f.s7);
    out.insert(out.end(), {'7', '7', '7', '7'});
    return out;
}

// `m` holds the whole message, or (headers only) its bytes up to its packed values, of a message of
// `total` bytes whose last four bytes are "7777" when `tail_7777` (read when m is whole).
std::vector<GribFieldBytes> check_grib2(Bytes m, std::size_t total, bool tail_7777) {
    const std::size_t present = m.size();
    if (total < 16 + 21 + 4)
        bad(fmt::format("its declared length of {} bytes is too short for a GRIB2 message", total));
    const unsigned char* d = m.data();
    std::size_t pos = 16;
    const std::size_t end = total - 4;  // where 7777 must be
    auto section_at = [&](std::size_t at, unsigned& number) -> std::size_t {
        if (at + 5 > end)
            bad(fmt::format("its section at byte {} runs past the end section at byte {}", at + 1, end + 1));
        need(at, 5, present);
        const std::uint64_t len = be(d + at, 4);
        number = d[at + 4];
        if (len < 5) bad(fmt::format("its section {} at byte {} declares a length of {} bytes", number, at + 1, len));
        if (at + len > end)
            bad(fmt::format("its section {} at byte {} declares {} bytes, past the end of the message ({} bytes)",
                            number, at + 1, len, total));
        return static_cast<std::size_t>(len);
    };
    unsigned num = 0;
    const std::size_t len1 = section_at(pos, num);
    if (num != 1) bad(fmt::format("its section after the indicator is number {}, not 1", num));
    if (len1 < 21) bad(fmt::format("its section 1 is {} bytes long, shorter than the 21 it needs", len1));
    const Range s1{pos, len1};
    pos += len1;

    std::vector<Grib2Sections> fields;
    Grib2Sections cur;
    std::optional<Grib2Grid> grid;
    std::optional<Grib2Packing> packing;
    std::optional<Range> defined_bitmap;  // the last section 6 with indicator 0
    std::vector<Range> bitmap_of_field;
    std::optional<SimplePacking> simple;  // of the last field
    unsigned last = 1;
    for (;;) {
        if (pos == end) {
            if (!tail_7777) bad("it does not end with the end section 7777");
            break;
        }
        if (pos + 4 <= end && pos + 4 <= present && std::memcmp(d + pos, "7777", 4) == 0)
            bad(fmt::format("its end section 7777 is at byte {} but it declares a length of {} bytes", pos + 1, total));
        const std::size_t len = section_at(pos, num);
        // Allowed successors (regulation 92.1.3): 1 -> 2|3, 2 -> 3, 3 -> 4, 4 -> 5, 5 -> 6, 6 -> 7,
        // 7 -> 2|3|4 (a further field) or 8.
        const bool ok = (last == 1 && (num == 2 || num == 3)) || (last == 2 && num == 3) || (last == 3 && num == 4) ||
                        (last == 4 && num == 5) || (last == 5 && num == 6) || (last == 6 && num == 7) ||
                        (last == 7 && (num == 2 || num == 3 || num == 4));
        if (!ok) bad(fmt::format("its section {} at byte {} follows section {}", num, pos + 1, last));
        const Range r{pos, len};
        const unsigned char* s = d + pos;
        if (num != 7) need(pos, len, present);  // only the data section's values may be unread
        switch (num) {
            case 2:
                cur.s2 = r;
                cur.s3.reset();
                break;
            case 3:
                grid = check_grib2_section3(s, len);
                cur.s3 = r;
                break;
            case 4:
                if (len < 9) bad(fmt::format("its section 4 is {} bytes long, shorter than the 9 it needs", len));
                cur.s4 = r;
                break;
            case 5:
                packing = check_grib2_section5(s, len, grid->points);
                cur.s5 = r;
                simple.reset();
                // Template 5.0: octets 12-15 R, 16-17 E, 18-19 D, 20 bits per value.
                // 0 bits per value (a constant field) only with D = 0, where every reading gives R.
                if (packing->templ == 0 && packing->bpv && *packing->bpv <= 32 &&
                    (*packing->bpv > 0 || signed16(s + 17) == 0))
                    if (const auto ref = ieee_single(s + 11)) {
                        simple = SimplePacking{*ref,          signed16(s + 15),  signed16(s + 17),
                                               *packing->bpv, packing->n_values, 0};
                    }
                break;
            case 6: {
                if (len < 6) bad(fmt::format("its section 6 is {} bytes long, shorter than the 6 it needs", len));
                const unsigned indicator = s[5];
                if (indicator == 0) {
                    if ((len - 6) * 8 < grid->points)
                        bad(fmt::format("its bitmap holds {} bits for a grid of {} points", (len - 6) * 8,
                                        grid->points));
                    defined_bitmap = r;
                    cur.s6 = r;
                } else if (indicator == 254) {
                    if (!defined_bitmap)
                        bad("its section 6 refers to a previously defined bitmap but none precedes it");
                    cur.s6 = *defined_bitmap;
                } else {
                    if (indicator == 255 && packing->n_values != grid->points)
                        bad(fmt::format("it declares {} values without a bitmap for a grid of {} points",
                                        packing->n_values, grid->points));
                    cur.s6 = r;
                }
                if (indicator != 255) simple.reset();
                break;
            }
            case 7:
                if (packing->templ == 0 && packing->bpv) {
                    const std::uint64_t need_bits = packing->n_values * *packing->bpv;
                    if (static_cast<std::uint64_t>(len - 5) * 8 < need_bits)
                        bad(fmt::format("its data section holds {} bytes but {} values of {} bits need {}", len - 5,
                                        packing->n_values, *packing->bpv, (need_bits + 7) / 8));
                }
                cur.s7 = r;
                fields.push_back(cur);
                bitmap_of_field.push_back(*cur.s6);
                if (simple) simple->data_offset = pos + 5;
                break;
            default:
                bad(fmt::format("its section at byte {} has the number {}", pos + 1, num));
        }
        last = num;
        pos += len;
    }
    if (fields.empty()) bad("it holds no data section (section 7)");
    if (last != 7) bad(fmt::format("its last section before 7777 is section {}, not 7", last));

    std::vector<GribFieldBytes> out;
    auto grid_key = [&](const Grib2Sections& f) {
        std::string key = "2:";
        key.append(reinterpret_cast<const char*>(d + f.s3->begin), f.s3->size);
        return key;
    };
    const bool single =
        fields.size() == 1 && bitmap_of_field[0].begin == fields[0].s6->begin && d[fields[0].s6->begin + 5] != 254;
    if (single) {
        std::string key = grid_key(fields[0]);
        out.push_back({std::move(m), std::move(key), simple});
        return out;
    }
    // A message read without its values has one field (read_raw_message reads the others whole).
    if (present < total) bad("its fields were not all read");
    for (std::size_t i = 0; i < fields.size(); ++i)
        out.push_back({build_grib2_field(m, fields[i], s1, bitmap_of_field[i]), grid_key(fields[i]), std::nullopt});
    return out;
}

// ---------------------------------------------------------------------------------------------
// GRIB1 (1-based octets). Section 0: 5-7 total length, 8 edition. PDS: 1-3 length, 5 centre, 7 grid
// id, 8 flags (0x80 GDS, 0x40 BMS). GDS: 1-3 length, 4 NV, 5 PV/PL location, 6 type; types 0, 4, 10,
// 14: 7-8 Ni, 9-10 Nj (0xFFFF: reduced, PL list of Nj 2-byte counts). BMS: 1-3 length, 4 unused
// bits. BDS: 1-3 length, 4 flags (0x80 spherical harmonics, 0x40 complex/second order) and unused
// bits (low 4), 11 bits per value. ECMWF's large messages (>= 8 MiB) set 0x800000 in the total
// length: total = (L & 0x7FFFFF) * 120 - (BDS length) + 4 when the BDS length is below 120.

// As check_grib2: `m` may hold only the bytes up to the packed values (then the BDS's first 11).
std::vector<GribFieldBytes> check_grib1(Bytes m, std::size_t total, bool tail_7777) {
    const std::size_t present = m.size();
    const unsigned char* d = m.data();
    const std::size_t end = total - 4;
    std::size_t pos = 8;
    auto section = [&](const char* name, std::size_t min_len) -> std::size_t {
        if (pos + 3 > end) bad(fmt::format("its {} at byte {} runs past the end of the message", name, pos + 1));
        need(pos, 3, present);
        const std::size_t len = static_cast<std::size_t>(be(d + pos, 3));
        if (len < min_len)
            bad(fmt::format("its {} at byte {} declares {} bytes, fewer than the {} it needs", name, pos + 1, len,
                            min_len));
        if (pos + len > end)
            bad(fmt::format("its {} at byte {} declares {} bytes, past the end of the message ({} bytes)", name,
                            pos + 1, len, total));
        return len;
    };
    const std::size_t pds_len = section("section 1 (PDS)", 28);
    need(pos, pds_len, present);
    const unsigned char* pds = d + pos;
    const bool has_gds = (pds[7] & 0x80) != 0, has_bms = (pds[7] & 0x40) != 0;
    pos += pds_len;
    std::string key = "1:";
    std::optional<std::uint64_t> points;
    if (has_gds) {
        const std::size_t len = section("section 2 (GDS)", 32);
        need(pos, len, present);
        const unsigned char* g = d + pos;
        key.append(reinterpret_cast<const char*>(g), len);
        const unsigned type = g[5];
        if (type == 0 || type == 4 || type == 10 || type == 14) {
            const std::uint64_t ni = be(g + 6, 2), nj = be(g + 8, 2);
            if (ni != 0xFFFF) {
                points = ni * nj;
            } else {
                const unsigned nv = g[3], pvpl = g[4];
                const std::size_t pl_at = (pvpl == 255 ? 33 : pvpl) + 4 * static_cast<std::size_t>(nv) - 1;
                if (pl_at + 2 * nj > len)
                    bad(fmt::format("its reduced grid's {} row counts run past the end of its GDS", nj));
                std::uint64_t sum = 0;
                for (std::size_t r = 0; r < nj; ++r) sum += be(g + pl_at + 2 * r, 2);
                points = sum;
            }
            check_points(*points);
        }
        pos += len;
    } else {
        key += fmt::format("centre {} grid {}", pds[4], pds[6]);
    }
    std::optional<std::uint64_t> bitmap_bits;
    if (has_bms) {
        const std::size_t len = section("section 3 (BMS)", 6);
        need(pos, len, present);
        const unsigned char* b = d + pos;
        if (be(b + 4, 2) == 0) bitmap_bits = static_cast<std::uint64_t>(len - 6) * 8 - b[3];
        pos += len;
    }
    // A large message's BDS length is a remainder; its real length runs to the 7777.
    const bool large = (be(d + 4, 3) & 0x800000) != 0;
    if (large && pos + 11 > end)
        bad(fmt::format("its section 4 (BDS) at byte {} runs past the end of the message", pos + 1));
    const std::size_t len4 = large ? end - pos : section("section 4 (BDS)", 11);
    need(pos, 11, present);
    const unsigned char* bds = d + pos;
    if (pos + len4 != end)
        bad(fmt::format("its sections end at byte {} but it declares a length of {} bytes", pos + len4 + 4, total));
    const unsigned bpv = bds[10];
    check_bits_per_value(bpv);
    // Octet 4's flag 0x10 (additional flags at octet 14) on grid-point simple packing (no 0x40, no 0x80) is
    // the matrix of values at each point (code table 11): no field bdisp reads, and ecCodes 2.28 aborts the
    // process (an assertion in its bitmap accessor) on a message that claims it without its matrix sections
    // (fuzz_grib, 2026-12-21).
    if ((bds[3] & 0xD0) == 0x10)
        bad(
            fmt::format("its data section's flags (0x{:02x}) ask for a matrix of values at each grid point, "
                        "which bdisp does not read",
                        bds[3]));
    if (points && bitmap_bits && *bitmap_bits < *points)
        bad(fmt::format("its bitmap holds {} bits for a grid of {} points", *bitmap_bits, *points));
    const bool grid_simple = (bds[3] & 0xC0) == 0;
    if (points && !has_bms && grid_simple && bpv > 0) {
        const std::uint64_t bits = static_cast<std::uint64_t>(len4 - 11) * 8;
        const unsigned unused = bds[3] & 0x0F;
        if (bits < unused || (bits - unused) / bpv < *points)
            bad(fmt::format("its data section holds {} bytes but {} values of {} bits need {}", len4 - 11, *points, bpv,
                            (*points * bpv + 7) / 8));
    }
    if (!tail_7777) bad("it does not end with the end section 7777");
    // Simple packing without bitmap on a grid of known points: BDS flags 0 (grid point, simple,
    // floating-point values, no additional flags), octets 5-6 E, 7-10 R (IBM), 11 bits per value;
    // D at PDS octets 27-28.
    std::optional<SimplePacking> simple;
    if (points && !has_bms && (bds[3] & 0xF0) == 0 && bpv <= 32 && (bpv > 0 || signed16(pds + 26) == 0))
        simple = SimplePacking{ibm_single(bds + 6), signed16(bds + 4), signed16(pds + 26), bpv, *points, pos + 11};
    std::vector<GribFieldBytes> out;
    out.push_back({std::move(m), std::move(key), simple});
    return out;
}

}  // namespace

std::uint64_t grib1_total_length(const unsigned char* d, std::size_t n) {
    if (n < 8) bad("it is shorter than the 8 bytes of a GRIB1 indicator section");
    const std::uint64_t len = be(d + 4, 3);
    if ((len & 0x800000) == 0) return len;
    // Large message: walk PDS, GDS, BMS to the BDS, whose length is the remainder.
    std::size_t pos = 8;
    auto skip = [&](const char* name) {
        if (pos + 3 > n) bad(fmt::format("it ends inside its {}", name));
        const std::size_t l = static_cast<std::size_t>(be(d + pos, 3));
        if (l < 3) bad(fmt::format("its {} at byte {} declares {} bytes", name, pos + 1, l));
        return l;
    };
    const std::size_t pds_len = skip("section 1 (PDS)");
    if (pos + 8 > n) bad("it ends inside its section 1 (PDS)");
    const unsigned flags = d[pos + 7];
    pos += pds_len;
    if (flags & 0x80) pos += skip("section 2 (GDS)");
    if (flags & 0x40) pos += skip("section 3 (BMS)");
    const std::uint64_t bds_len = skip("section 4 (BDS)");
    std::uint64_t total = (len & 0x7FFFFF) * 120;
    if (bds_len < 120) total = total - bds_len + 4;
    return total;
}

namespace {

bool read_exact(std::FILE* f, unsigned char* p, std::size_t n) { return std::fread(p, 1, n, f) == n; }

[[noreturn]] void truncated(std::uint64_t declared, std::uint64_t present) {
    bad(fmt::format("truncated GRIB message (it declares {} bytes, the file ends after {})", declared, present));
}

// The sections of the message at `start` (of `declared` bytes; its first `have` bytes, the
// indicator, are in `b`) up to its first packed value, and its last four bytes, when it is one
// field of simple packing without a bitmap whose sections lead plainly there: GRIB2 sections 1,
// (2), 3, 4, 5 (template 5.0), 6 (indicator 255), 7 ending at the 7777; GRIB1 PDS (no BMS),
// (GDS), a BDS of grid-point simple packing ending at the 7777. False for anything else (the
// caller reads the message whole, and check_and_split_message says what is wrong with it).
bool read_headers(std::FILE* f, std::uint64_t start, std::uint64_t declared, Bytes& b, bool& tail_7777) {
    constexpr std::uint64_t max_header_section = std::uint64_t{64} << 20;  // a bitmap of 2^28 points is 32 MiB
    const std::uint64_t end = declared - 4;
    std::uint64_t pos = b.size();
    auto take = [&](std::uint64_t n) {
        const std::size_t at = b.size();
        b.resize(at + static_cast<std::size_t>(n));
        return read_exact(f, b.data() + at, static_cast<std::size_t>(n));
    };
    if (b[7] == 2) {
        unsigned last = 0;
        for (;;) {
            if (pos + 5 > end || !take(5)) return false;
            const unsigned char* h = b.data() + pos;
            const std::uint64_t len = be(h, 4);
            const unsigned num = h[4];
            if (len < 5 || pos + len > end || len > max_header_section) return false;
            const bool next = (last == 0 && num == 1) || (last == 1 && (num == 2 || num == 3)) ||
                              (last == 2 && num == 3) || (last == 3 && num == 4) || (last == 4 && num == 5) ||
                              (last == 5 && num == 6) || (last == 6 && num == 7);
            if (!next) return false;
            if (num == 7) {
                if (pos + len != end) return false;
                break;
            }
            if (!take(len - 5)) return false;
            const unsigned char* sec = b.data() + pos;
            if (num == 5 && (len < 11 || be(sec + 9, 2) != 0)) return false;
            if (num == 6 && (len < 6 || sec[5] != 255)) return false;
            pos += len;
            last = num;
        }
    } else {
        if ((be(b.data() + 4, 3) & 0x800000) != 0) return false;
        if (pos + 3 > end || !take(3)) return false;
        const std::uint64_t pds_len = be(b.data() + pos, 3);
        if (pds_len < 28 || pos + pds_len > end || !take(pds_len - 3)) return false;
        const unsigned flags = b[static_cast<std::size_t>(pos) + 7];
        if ((flags & 0x40) != 0) return false;
        pos += pds_len;
        if ((flags & 0x80) != 0) {
            if (pos + 3 > end || !take(3)) return false;
            const std::uint64_t len = be(b.data() + pos, 3);
            if (len < 32 || pos + len > end || len > max_header_section || !take(len - 3)) return false;
            pos += len;
        }
        if (pos + 11 > end || !take(11)) return false;
        const unsigned char* bds = b.data() + pos;
        if (be(bds, 3) < 11 || pos + be(bds, 3) != end || (bds[3] & 0xF0) != 0) return false;
    }
    unsigned char tail[4];
    if (::fseeko(f, static_cast<off_t>(start + end), SEEK_SET) != 0 || !read_exact(f, tail, 4)) return false;
    tail_7777 = std::memcmp(tail, "7777", 4) == 0;
    return true;
}

}  // namespace

RawMessage read_raw_message(std::FILE* f, std::uint64_t max_gap_bytes, bool headers_only,
                            std::optional<std::uint64_t> stream_size) {
    RawMessage out;
    const off_t here = ::ftello(f);
    std::uint64_t pos = here < 0 ? 0 : static_cast<std::uint64_t>(here);
    std::optional<std::uint64_t> file_size = stream_size;
    struct stat st {};
    if (!file_size && ::fstat(::fileno(f), &st) == 0 && S_ISREG(st.st_mode))
        file_size = static_cast<std::uint64_t>(st.st_size);

    // A sliding window of the last four bytes read, looking for "GRIB".
    const std::uint64_t gap_start = pos;
    std::uint32_t window = 0;
    std::uint64_t seen = 0;
    constexpr std::uint32_t grib = 0x47524942U;  // "GRIB"
    for (;;) {
        const int c = std::getc(f);
        if (c == EOF) {
            out.status = RawMessage::Status::end;
            return out;
        }
        ++pos;
        ++seen;
        window = (window << 8) | static_cast<std::uint32_t>(c);
        if (seen >= 4 && window == grib) {
            const std::uint64_t start = pos - 4;
            unsigned char head[16];
            std::memcpy(head, "GRIB", 4);
            if (!read_exact(f, head + 4, 4)) bad("truncated GRIB message (the file ends inside its indicator section)");
            const unsigned edition = head[7];
            if (edition == 1 || edition == 2) {
                std::uint64_t declared = 0;
                std::size_t have = 8;
                if (edition == 2) {
                    if (!read_exact(f, head + 8, 8))
                        bad("truncated GRIB message (the file ends inside its indicator section)");
                    declared = be(head + 8, 8);
                    have = 16;
                } else {
                    declared = be(head + 4, 3);
                    if (declared & 0x800000) declared = (declared & 0x7FFFFF) * 120;  // an upper bound, see below
                }
                if (declared > max_message_bytes)
                    bad(fmt::format("it declares a length of {} bytes, more than the {} bdisp reads", declared,
                                    max_message_bytes));
                if (declared < have) bad(fmt::format("it declares a length of {} bytes", declared));
                const bool large1 = edition == 1 && (be(head + 4, 3) & 0x800000) != 0;
                if (file_size && start + declared > *file_size && !large1) truncated(declared, *file_size - start);
                // A large GRIB1 message's bound (up to 1 GB) is cut to the bytes the file holds:
                // no 16 MiB read (and allocation) for a few bytes of a corrupt length.
                if (large1 && file_size && start + declared > *file_size) declared = *file_size - start;
                out.bytes.assign(head, head + have);
                if (headers_only && file_size && !large1) {
                    if (read_headers(f, start, declared, out.bytes, out.ends_with_7777)) {
                        out.status = RawMessage::Status::message;
                        out.offset = start;
                        out.headers_only = true;
                        out.total = declared;
                        return out;
                    }
                    // Read it whole from after its indicator, as without headers_only.
                    out.bytes.assign(head, head + have);
                    if (::fseeko(f, static_cast<off_t>(start + have), SEEK_SET) != 0)
                        bad("cannot seek back to the start of a GRIB message");
                }
                // Read in steps so that a stream of unknown size cannot make us allocate a huge length at once.
                constexpr std::size_t step = std::size_t{16} << 20;
                while (out.bytes.size() < declared) {
                    const std::size_t at = out.bytes.size();
                    const std::size_t n = static_cast<std::size_t>(std::min<std::uint64_t>(declared - at, step));
                    out.bytes.resize(at + n);
                    const std::size_t got = std::fread(out.bytes.data() + at, 1, n, f);
                    if (got < n) {
                        out.bytes.resize(at + got);
                        if (!large1) truncated(declared, out.bytes.size());
                        break;
                    }
                }
                if (large1) {
                    const std::uint64_t real = grib1_total_length(out.bytes.data(), out.bytes.size());
                    if (real > out.bytes.size()) truncated(real, out.bytes.size());
                    out.bytes.resize(static_cast<std::size_t>(real));
                    if (::fseeko(f, static_cast<off_t>(start + real), SEEK_SET) != 0)
                        bad("cannot seek past a large GRIB1 message");
                }
                out.status = RawMessage::Status::message;
                out.offset = start;
                return out;
            }
            // "GRIB" inside other bytes: go on looking from the byte after its G.
            if (::fseeko(f, static_cast<off_t>(start + 1), SEEK_SET) != 0) {
                out.status = RawMessage::Status::end;
                return out;
            }
            pos = start + 1;
            seen = 0;
            window = 0;
        }
        if (pos - gap_start >= max_gap_bytes) {
            out.status = RawMessage::Status::no_indicator;
            return out;
        }
    }
}

std::vector<GribFieldBytes> check_and_split_message(std::vector<unsigned char> message) {
    if (message.size() < 8 || std::memcmp(message.data(), "GRIB", 4) != 0) bad("it does not start with GRIB");
    const unsigned edition = message[7];
    if (edition == 2) {
        if (message.size() < 16) bad("it is shorter than the 16 bytes of a GRIB2 indicator section");
        const std::uint64_t declared = be(message.data() + 8, 8);
        if (declared != message.size())
            bad(fmt::format("it declares {} bytes but {} were given", declared, message.size()));
        const bool tail = std::memcmp(message.data() + message.size() - 4, "7777", 4) == 0;
        return check_grib2(std::move(message), static_cast<std::size_t>(declared), tail);
    }
    if (edition == 1) {
        const std::uint64_t declared = grib1_total_length(message.data(), message.size());
        if (declared != message.size())
            bad(fmt::format("it declares {} bytes but {} were given", declared, message.size()));
        const bool tail = message.size() >= 12 && std::memcmp(message.data() + message.size() - 4, "7777", 4) == 0;
        return check_grib1(std::move(message), static_cast<std::size_t>(declared), tail);
    }
    bad(fmt::format("its edition number is {}, not 1 or 2", edition));
}

std::vector<GribFieldBytes> check_message_headers(std::vector<unsigned char> head, std::uint64_t total,
                                                  bool ends_with_7777) {
    if (head.size() < 8 || std::memcmp(head.data(), "GRIB", 4) != 0) bad("it does not start with GRIB");
    if (total > max_message_bytes || total < head.size()) bad(fmt::format("it declares a length of {} bytes", total));
    const auto n = static_cast<std::size_t>(total);
    if (head[7] == 2) return check_grib2(std::move(head), n, ends_with_7777);
    if (head[7] == 1) return check_grib1(std::move(head), n, ends_with_7777);
    bad(fmt::format("its edition number is {}, not 1 or 2", head[7]));
}

std::vector<GribFieldBytes> check_raw_message(RawMessage& raw, std::FILE* f, std::optional<std::uint64_t> stream_size) {
    if (!raw.headers_only) return check_and_split_message(std::move(raw.bytes));
    std::vector<GribFieldBytes> fields = check_message_headers(std::move(raw.bytes), raw.total, raw.ends_with_7777);
    if (fields.front().simple) return fields;
    if (::fseeko(f, static_cast<off_t>(raw.offset), SEEK_SET) != 0) bad("cannot seek back to the start of the message");
    raw = read_raw_message(f, 4, false, stream_size);  // "GRIB" is at the position
    if (raw.status != RawMessage::Status::message) bad("it cannot be read again");
    return check_and_split_message(std::move(raw.bytes));
}

std::vector<unsigned char> grib1_header_message(const std::vector<unsigned char>& head) {
    if (head.size() < 8 + 28 + 11 || head[7] != 1) bad("it is not the header of a GRIB1 message");
    std::vector<unsigned char> m(head);
    const std::size_t bds = m.size() - 11;
    m.push_back(0);  // the BDS is 12 bytes long: its 11 and one byte of no value
    m[bds] = 0;      // octets 1-3: length 12
    m[bds + 1] = 0;
    m[bds + 2] = 12;
    m[bds + 3] = m[bds + 3] & 0xF0;  // flags kept (grid point, simple), 0 unused bits
    m[bds + 10] = 0;                 // 0 bits per value
    m.insert(m.end(), {'7', '7', '7', '7'});
    const std::size_t total = m.size();
    m[4] = static_cast<unsigned char>((total >> 16) & 0xFF);
    m[5] = static_cast<unsigned char>((total >> 8) & 0xFF);
    m[6] = static_cast<unsigned char>(total & 0xFF);
    return m;
}

double SimplePacking::value(std::uint64_t x) const {
    // ecCodes' grib_power: 2^E and 10^-D by repeated multiplication or division (so that the
    // values equal ecCodes' to the bit), then (X 2^E + R) 10^-D as grib_decode_double_array has it.
    auto power = [](long s, double n) {
        double v = 1.0;
        for (; s < 0; ++s) v /= n;
        for (; s > 0; --s) v *= n;
        return v;
    };
    const double s = power(binary_scale, 2.0), d = power(-decimal_scale, 10.0);
    return (static_cast<double>(x) * s + reference) * d;
}

namespace {

// The reference date and time as coded in section 1 (GRIB2 octets 13-18; GRIB1 octets 13-17 and
// 25, the century); nullopt when the bytes are too few or the date is not valid.
struct CodedTime {
    int year = 0, month = 0, day = 0, hour = 0, minute = 0;
};
std::optional<CodedTime> coded_time(const std::vector<unsigned char>& bytes) {
    if (bytes.size() < 8) return std::nullopt;
    CodedTime t;
    if (bytes[7] == 2) {
        constexpr std::size_t s1 = 16;  // section 1 follows the 16-byte indicator
        if (bytes.size() < s1 + 18 || bytes[s1 + 4] != 1) return std::nullopt;
        t.year = bytes[s1 + 12] << 8 | bytes[s1 + 13];
        t.month = bytes[s1 + 14];
        t.day = bytes[s1 + 15];
        t.hour = bytes[s1 + 16];
        t.minute = bytes[s1 + 17];
    } else if (bytes[7] == 1) {
        constexpr std::size_t s1 = 8;  // section 1 follows the 8-byte indicator
        if (bytes.size() < s1 + 25) return std::nullopt;
        const int century = bytes[s1 + 24], year_of_century = bytes[s1 + 12];
        t.year = 100 * (century - 1) + year_of_century;
        t.month = bytes[s1 + 13];
        t.day = bytes[s1 + 14];
        t.hour = bytes[s1 + 15];
        t.minute = bytes[s1 + 16];
    } else {
        return std::nullopt;
    }
    if (!is_valid_date(t.year, t.month, t.day) || t.hour > 23 || t.minute > 59) return std::nullopt;
    return t;
}

}  // namespace

std::optional<std::int64_t> reference_time_s(const std::vector<unsigned char>& bytes) {
    const std::optional<CodedTime> t = coded_time(bytes);
    if (!t) return std::nullopt;
    return days_from_civil(t->year, t->month, t->day) * seconds_per_day + t->hour * 3600 + t->minute * 60;
}

std::optional<CodedLevel> grib2_kind_level(const unsigned char* section, std::size_t len) {
    if (len < 34) return std::nullopt;
    // Octets 8-9 the template; 23 and 29 the types of the fixed surfaces, 24 and 25-28 the first
    // one's scale factor and scaled value (1-based, templates 4.0, 4.1, 4.8, 4.11).
    const std::uint64_t pdt = be(section + 7, 2);
    const unsigned type1 = section[22], type2 = section[28], factor = section[23];
    const std::uint64_t value = be(section + 24, 4);
    if ((pdt != 0 && pdt != 1 && pdt != 8 && pdt != 11) || (type1 != 100 && type1 != 105) || type2 != 255 ||
        factor == 0xFF || value == 0xFFFFFFFFU)
        return std::nullopt;
    CodedLevel level;
    level.masked = true;
    level.edition = 2;
    // GRIB2 signed octets are a sign bit and a magnitude (WMO FM 92 regulation 92.1.5).
    level.scale_factor = (factor & 0x80U) != 0 ? -static_cast<long>(factor & 0x7FU) : static_cast<long>(factor);
    level.scaled_value = static_cast<std::uint32_t>(value);
    return level;
}

std::optional<CodedLevel> grib1_kind_level(const unsigned char* pds, std::size_t len) {
    if (len < 12) return std::nullopt;
    const unsigned type = pds[9];  // octet 10: indicatorOfTypeOfLevel; 11-12 the level
    if (type != 100 && type != 109 && type != 210) return std::nullopt;
    CodedLevel level;
    level.masked = true;
    level.edition = 1;
    level.scaled_value = static_cast<std::uint32_t>(be(pds + 10, 2));
    return level;
}

std::optional<HeaderTemplate> header_template(const std::vector<unsigned char>& bytes) {
    const std::size_t n = bytes.size();
    if (n < 8 || std::memcmp(bytes.data(), "GRIB", 4) != 0) return std::nullopt;
    const unsigned char* b = bytes.data();
    HeaderTemplate t;
    std::string& key = t.key;
    auto append = [&key, b](std::size_t at, std::size_t len) {
        key.append(reinterpret_cast<const char*>(b + at), len);
    };
    // Zeroes `count` bytes of the key from `from` (an index into the key).
    auto zero = [&key](std::size_t from, std::size_t count) {
        std::fill_n(key.begin() + static_cast<std::ptrdiff_t>(from), count, '\0');
    };
    const std::optional<CodedTime> time = coded_time(bytes);
    if (!time) return std::nullopt;
    if (b[7] == 2) {
        if (n < 16) return std::nullopt;
        append(6, 2);  // discipline, edition (the total length is left out)
        std::size_t at = 16;
        bool have4 = false, have5 = false;
        while (at + 5 <= n) {
            const std::uint64_t len = be(b + at, 4);
            const unsigned number = b[at + 4];
            if (number == 7) break;
            if (len < 5 || at + len > n) return std::nullopt;
            key.push_back(static_cast<char>('0' + number));
            const std::size_t start = key.size();  // where the section's bytes go in the key
            if (number == 1) {                     // octets 13-19: year, month, day, hour, minute, second
                if (len < 21) return std::nullopt;
                append(at, static_cast<std::size_t>(len));
                zero(start + 12, 7);
            } else if (number == 4) {  // templates 4.0 and 4.1 only: forecastTime at octets 19-22
                const std::uint64_t templ = len >= 9 ? be(b + at + 7, 2) : 999;
                if ((templ != 0 && templ != 1) || len < 34 || b[at + 17] != 1) return std::nullopt;  // unit: hour
                append(at, static_cast<std::size_t>(len));
                t.step_h = static_cast<double>(be(b + at + 18, 4));
                zero(start + 18, 4);
                if (const std::optional<CodedLevel> level = grib2_kind_level(b + at, static_cast<std::size_t>(len))) {
                    t.level = *level;
                    zero(start + 24, 4);  // octets 25-28, the level's scaled value
                }
                have4 = true;
            } else if (number == 5) {  // simple packing: R, E, D and the bits (octets 12-21) left out
                if (len < 11 || be(b + at + 9, 2) != 0) return std::nullopt;
                append(at, 11);
                have5 = true;
            } else if (number == 6) {
                if (len < 6) return std::nullopt;
                append(at, 6);
            } else {
                append(at, static_cast<std::size_t>(len));
            }
            at += static_cast<std::size_t>(len);
        }
        if (!have4 || !have5) return std::nullopt;
    } else if (b[7] == 1) {
        constexpr std::size_t pds = 8;
        if (n < pds + 28) return std::nullopt;
        const std::size_t len = static_cast<std::size_t>(be(b + pds, 3));
        if (len < 28 || pds + len > n) return std::nullopt;
        const unsigned unit = b[pds + 17], p1 = b[pds + 18], p2 = b[pds + 19], range = b[pds + 20];
        if (unit != 1 || (range != 0 && range != 1 && range != 10)) return std::nullopt;
        t.step_h = range == 10 ? static_cast<double>(p1 * 256 + p2) : static_cast<double>(p1);
        key.push_back('1');
        append(pds, len);
        // Octets 13-17 (date and time), 19-20 (P1, P2), 25 (century) and 27-28 (D) left out.
        const std::size_t base = key.size() - len;
        for (const auto& [from, count] : {std::pair<std::size_t, std::size_t>{12, 5}, {18, 2}, {24, 1}, {26, 2}})
            zero(base + from, count);
        if (const std::optional<CodedLevel> level = grib1_kind_level(b + pds, len)) {
            t.level = *level;
            zero(base + 10, 2);  // octets 11-12, the level
        }
        std::size_t at = pds + len;
        const unsigned flags = b[pds + 7];
        if ((flags & 0x40U) != 0) return std::nullopt;  // a bitmap
        if ((flags & 0x80U) != 0) {
            if (at + 3 > n) return std::nullopt;
            const std::size_t gds = static_cast<std::size_t>(be(b + at, 3));
            if (gds < 3 || at + gds > n) return std::nullopt;
            append(at, gds);
            at += gds;
        }
        if (at + 4 > n) return std::nullopt;
        append(at + 3, 1);  // the BDS flags (packing); E, R and the bits left out
    } else {
        return std::nullopt;
    }
    t.data_date = time->year * 10000L + time->month * 100L + time->day;
    t.data_time = time->hour * 100L + time->minute;
    return t;
}

}  // namespace bdisp::ingest
