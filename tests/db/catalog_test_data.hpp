#pragma once
// The test atmosphere of the catalog tests (tests/db/test_catalog.cpp, tests/pipeline/): values that
// are closed forms of the level and key, and a small profile assembler written for the test
// (complete when every isobaric level has t, u, v and z), so the catalog is tested without the GRIB
// stage.

#include "core/constants.hpp"
#include "core/field_value.hpp"
#include "db/catalog.hpp"
#include "tests/db/catalog_dump.hpp"

#include <gtest/gtest.h>

#include <fmt/core.h>

#include <cmath>
#include <map>
#include <string>
#include <vector>

namespace bdisp::test {

using db::AssembledProfile;
using db::Catalog;
using db::DecodedFile;
using db::SourceFile;

inline const std::vector<double> levels_pa = {100000, 85000, 50000, 10000};

// Closed forms of the test atmosphere at pressure p for a key.
inline double t_of(double p, const ProfileKey& k) { return 200.0 + p / 1000.0 + 0.01 * k.step_h; }
inline double u_of(double p, const ProfileKey& k) { return 5.0 + p / 1e4 + static_cast<double>(k.ensemble_number); }
inline double v_of(double p, const ProfileKey&) { return -p / 1e4; }
inline double z_of(double p, const ProfileKey&) { return constants::g0_m_s2 * 7000.0 * std::log(1e5 / p); }

inline std::vector<FieldValue> values_for(const ProfileKey& k, const std::vector<std::string>& vars,
                                          long first_message = 1) {
    std::vector<FieldValue> out;
    long m = first_message;
    for (const auto& var : vars)
        for (double p : levels_pa) {
            FieldValue fv;
            fv.key = k;
            fv.level = p;
            fv.variable = var;
            fv.value = var == "t" ? t_of(p, k) : var == "u" ? u_of(p, k) : var == "v" ? v_of(p, k) : z_of(p, k);
            fv.message_index = m++;
            out.push_back(fv);
        }
    return out;
}

inline AssembledProfile test_assembler(const ProfileKey& key, const std::vector<FieldValue>& values) {
    std::map<double, std::map<std::string, double>> by_level;
    for (const auto& fv : values)
        if (fv.level_type == LevelType::isobaric) by_level[fv.level][fv.variable] = fv.value;
    AssembledProfile out;
    SiteProfile p;
    p.key = key;
    p.level_type = "isobaric";
    for (auto it = by_level.rbegin(); it != by_level.rend(); ++it) {
        for (const char* var : {"t", "u", "v", "z"})
            if (!it->second.count(var)) {
                out.missing += fmt::format("{}{} at {} Pa", out.missing.empty() ? "" : ", ", var, it->first);
            }
        if (!out.missing.empty()) continue;
        auto& m = it->second;
        p.levels.push_back(
            {it->first, geometric_from_geopotential_height_m(m["z"] / constants::g0_m_s2), m["u"], m["v"], m["t"]});
    }
    if (out.missing.empty()) out.profile = p;
    return out;
}

inline SourceFile file_named(const std::string& path, const std::string& hash = "0000000000000001") {
    return SourceFile{path, 1234, 1700000000, hash, "interp=bilinear", {}};
}

inline DecodedFile decoded(std::vector<FieldValue> v) {
    DecodedFile d;
    d.n_messages = static_cast<long>(v.size()) + 2;
    d.n_skipped = 2;
    d.values = std::move(v);
    return d;
}

inline ProfileKey an_key(UtcSeconds base) { return ProfileKey{ProfileKind::analysis, base, 0.0, 0}; }
inline ProfileKey fc_key(UtcSeconds base, double step_h) { return ProfileKey{ProfileKind::forecast, base, step_h, 0}; }

inline constexpr UtcSeconds t0 = 1577836800;  // 2020-01-01T00:00:00Z

inline std::string dump(Catalog& cat) {
    EXPECT_EQ(test::catalog_invariant_violation(cat), "");
    return test::catalog_content(cat);
}

}  // namespace bdisp::test
