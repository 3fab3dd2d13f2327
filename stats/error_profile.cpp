#include "stats/error_profile.hpp"

#include <fmt/core.h>

#include <algorithm>
#include <cmath>
#include <map>

namespace bdisp::stats {

const char* to_string(PairStatus s) noexcept {
    switch (s) {
        case PairStatus::used:
            return "used";
        case PairStatus::not_covering:
            return "not covering the altitude range";
        case PairStatus::level_set_differs:
            return "levels differ from the first analysis";
        case PairStatus::invalid:
            return "invalid profile";
    }
    return "?";
}

std::optional<std::string> profile_problem(const SiteProfile& profile) {
    const auto& lv = profile.levels;
    if (lv.size() < 2) return fmt::format("profile has {} level(s), at least 2 are needed", lv.size());
    for (std::size_t k = 0; k < lv.size(); ++k) {
        const auto& l = lv[k];
        if (!std::isfinite(l.altitude_m) || !std::isfinite(l.u_m_s) || !std::isfinite(l.v_m_s) ||
            !std::isfinite(l.temperature_k) || !std::isfinite(l.pressure_pa))
            return fmt::format("level {} has a non-finite value", k);
        if (!(l.pressure_pa > 0.0)) return fmt::format("level {} has pressure {} Pa <= 0", k, l.pressure_pa);
        if (k > 0 && !(l.altitude_m > lv[k - 1].altitude_m))
            return fmt::format("altitudes not strictly increasing at level {} ({} m after {} m)", k, l.altitude_m,
                               lv[k - 1].altitude_m);
    }
    return std::nullopt;
}

bool covers_range(const SiteProfile& profile, const StatsOptions& options) noexcept {
    if (profile.levels.empty()) return false;
    return profile.levels.front().altitude_m <= options.zmin_m + options.coverage_tolerance_m &&
           profile.levels.back().altitude_m >= options.zmax_m - options.coverage_tolerance_m;
}

namespace {

// The segment [k, k+1] of the levels used at each altitude (altitudes increasing, so k only moves up).
template <class F>
void for_each_segment(const SiteProfile& profile, std::span<const double> altitudes_m, F&& f) {
    const auto& lv = profile.levels;
    std::size_t k = 0;
    for (std::size_t i = 0; i < altitudes_m.size(); ++i) {
        const double z = altitudes_m[i];
        while (k + 2 < lv.size() && lv[k + 1].altitude_m < z) ++k;
        const auto& a = lv[k];
        const auto& b = lv[k + 1];
        f(i, a, b, (z - a.altitude_m) / (b.altitude_m - a.altitude_m));  // w: 0 at a, 1 at b
    }
}

}  // namespace

std::vector<InterpolationStencil> interpolation_stencils(const SiteProfile& profile,
                                                         std::span<const double> altitudes_m) {
    std::vector<InterpolationStencil> out(altitudes_m.size());
    for_each_segment(profile, altitudes_m, [&](std::size_t i, const ProfileLevel& a, const ProfileLevel& b, double w) {
        out[i] = {a.altitude_m, b.altitude_m, w};
    });
    return out;
}

std::vector<VariableValues> interpolate_profile(const SiteProfile& profile, std::span<const double> altitudes_m) {
    std::vector<VariableValues> out(altitudes_m.size());
    for_each_segment(profile, altitudes_m, [&](std::size_t i, const ProfileLevel& a, const ProfileLevel& b, double w) {
        auto lin = [w](double xa, double xb) { return xa + w * (xb - xa); };
        out[i][index_of(Variable::u)] = lin(a.u_m_s, b.u_m_s);
        out[i][index_of(Variable::v)] = lin(a.v_m_s, b.v_m_s);
        out[i][index_of(Variable::t)] = lin(a.temperature_k, b.temperature_k);
        out[i][index_of(Variable::p)] = std::exp(lin(std::log(a.pressure_pa), std::log(b.pressure_pa)));
    });
    return out;
}

LevelErrors level_errors(const SiteProfile& forecast, const SiteProfile& analysis, const StatsOptions& options) {
    LevelErrors out;
    const auto& an = analysis.levels;
    for (std::size_t k = 0; k < an.size(); ++k) {
        if (an[k].altitude_m < options.zmin_m || an[k].altitude_m > options.zmax_m) continue;
        out.level_index.push_back(static_cast<int>(k));
        out.altitude_m.push_back(an[k].altitude_m);
    }
    const auto fc = interpolate_profile(forecast, out.altitude_m);
    out.error.resize(fc.size());
    for (std::size_t i = 0; i < fc.size(); ++i) {
        const auto& a = an[static_cast<std::size_t>(out.level_index[i])];
        out.error[i] = {fc[i][0] - a.u_m_s, fc[i][1] - a.v_m_s, fc[i][2] - a.temperature_k, fc[i][3] - a.pressure_pa};
    }
    return out;
}

GridErrors grid_errors(const SiteProfile& forecast, const SiteProfile& analysis, const StatsOptions& options) {
    const int n = options.n_grid();
    std::vector<double> z(static_cast<std::size_t>(n));
    for (int c = 0; c < n; ++c) z[static_cast<std::size_t>(c)] = options.zmin_m + c * options.dz_m;
    const auto fc = interpolate_profile(forecast, z);
    const auto an = interpolate_profile(analysis, z);
    GridErrors out;
    for (auto& e : out) e.resize(z.size());
    for (std::size_t c = 0; c < z.size(); ++c)
        for (std::size_t v = 0; v < n_variables; ++v) out[v][c] = fc[c][v] - an[c][v];
    return out;
}

Pairing match_pairs(std::span<const SiteProfile> forecasts, std::span<const SiteProfile> analyses, double lead_h) {
    std::map<UtcSeconds, std::size_t> by_valid;  // first analysis at each valid time
    for (std::size_t i = 0; i < analyses.size(); ++i)
        if (analyses[i].key.kind == ProfileKind::analysis) by_valid.emplace(analyses[i].key.valid_time(), i);
    Pairing out;
    for (std::size_t i = 0; i < forecasts.size(); ++i) {
        const auto& key = forecasts[i].key;
        if (key.kind != ProfileKind::forecast || std::abs(key.step_h - lead_h) * 3600.0 > 1.0) continue;
        const auto it = by_valid.find(key.valid_time());
        if (it == by_valid.end())
            ++out.n_without_analysis;
        else
            out.pairs.push_back({i, it->second});
    }
    return out;
}

}  // namespace bdisp::stats
