#include "ingest/profile_assembler.hpp"

#include "core/constants.hpp"
#include "core/error.hpp"
#include "ingest/hybrid_levels.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <map>
#include <set>
#include <tuple>

namespace bdisp::ingest {

std::string AssemblyResult::missing_text() const {
    std::string s;
    for (const auto& m : missing) {
        if (!s.empty()) s += "; ";
        s += m;
    }
    return s;
}

namespace {

std::string where(const FieldValue& v) {
    return fmt::format("{} message {}", v.file.empty() ? std::string("(unknown file)") : v.file, v.message_index);
}

bool same_value(double a, double b) {
    return a == b || std::fabs(a - b) <= 1e-9 * std::max(std::fabs(a), std::fabs(b));
}

// "2-4, 7, 9-10" from sorted level numbers.
std::string ranges_text(const std::vector<long>& levels) {
    std::string s;
    for (std::size_t i = 0; i < levels.size();) {
        std::size_t j = i;
        while (j + 1 < levels.size() && levels[j + 1] == levels[j] + 1) ++j;
        if (!s.empty()) s += ", ";
        s += i == j ? fmt::format("{}", levels[i]) : fmt::format("{}-{}", levels[i], levels[j]);
        i = j + 1;
    }
    return s;
}

using Slot = std::tuple<LevelType, double, std::string>;

struct Family {
    std::map<Slot, const FieldValue*> values;
    bool any = false;
    const double* get(LevelType t, double level, const std::string& var) const {
        auto it = values.find(Slot{t, level, var});
        return it == values.end() ? nullptr : &it->second->value;
    }
};

std::optional<SiteProfile> assemble_isobaric(const ProfileKey& key, const Family& f, const AssembleOptions& opt,
                                             std::vector<std::string>& missing) {
    std::set<double> levels;
    for (const auto& [slot, v] : f.values)
        if (std::get<0>(slot) == LevelType::isobaric) levels.insert(std::get<1>(slot));
    std::map<std::string, std::vector<std::string>> lacking;  // variable -> levels
    SiteProfile p;
    p.key = key;
    p.level_type = "isobaric";
    for (auto it = levels.rbegin(); it != levels.rend(); ++it) {
        const double lev = *it;
        const double* u = f.get(LevelType::isobaric, lev, "u");
        const double* v = f.get(LevelType::isobaric, lev, "v");
        const double* t = f.get(LevelType::isobaric, lev, "t");
        const double* z = f.get(LevelType::isobaric, lev, "z");
        const double* gh = f.get(LevelType::isobaric, lev, "gh");
        const std::string lt = level_text(LevelType::isobaric, lev);
        if (!u) lacking["u"].push_back(lt);
        if (!v) lacking["v"].push_back(lt);
        if (!t) lacking["t"].push_back(lt);
        if (!z && !gh) lacking["z or gh"].push_back(lt);
        if (!u || !v || !t || (!z && !gh)) continue;
        // Geopotential height H = Phi/g0 (gpm), then geometric altitude h = R H/(R - H).
        const double h_gpm = z ? *z / constants::g0_m_s2 : *gh;
        p.levels.push_back({lev, geometric_from_geopotential_height_m(h_gpm), *u, *v, *t});
    }
    for (const auto& [var, lv] : lacking) {
        std::string s = var + " at ";
        for (std::size_t i = 0; i < lv.size(); ++i) s += (i ? ", " : "") + lv[i];
        missing.push_back(s);
    }
    if (!lacking.empty()) return std::nullopt;
    if (p.levels.size() < opt.min_levels) {
        missing.push_back(
            fmt::format("at least {} pressure levels (only {} present)", opt.min_levels, p.levels.size()));
        return std::nullopt;
    }
    std::sort(p.levels.begin(), p.levels.end(),
              [](const ProfileLevel& a, const ProfileLevel& b) { return a.altitude_m < b.altitude_m; });
    return p;
}

std::optional<SiteProfile> assemble_hybrid(const ProfileKey& key, const Family& f, const AssembleOptions& opt,
                                           std::vector<std::string>& missing) {
    const FieldValue* pv_owner = nullptr;
    std::set<long> levels;
    for (const auto& [slot, v] : f.values) {
        if (std::get<0>(slot) != LevelType::hybrid) continue;
        levels.insert(std::lround(std::get<1>(slot)));
        if (v->pv) {
            if (!pv_owner)
                pv_owner = v;
            else if (*pv_owner->pv != *v->pv)
                throw DataError(fmt::format("the hybrid-level PV coefficients of {} and {} differ for the same profile",
                                            where(*pv_owner), where(*v)));
        }
    }
    const double* lnsp = f.get(LevelType::surface, 0.0, "lnsp");
    const double* zs = f.get(LevelType::surface, 0.0, "z");
    bool ok = true;
    if (!lnsp) missing.push_back("lnsp (surface)"), ok = false;
    if (!zs) missing.push_back("z (surface geopotential)"), ok = false;
    if (levels.empty()) {
        missing.push_back("t, u, v, q on model levels");
        return std::nullopt;
    }
    if (!pv_owner) {
        missing.push_back("the PV coefficients of the hybrid levels");
        return std::nullopt;
    }
    const int nlev = hybrid_level_count(*pv_owner->pv);
    if (*levels.rbegin() > nlev)
        throw DataError(fmt::format("{}: model level {} is beyond the {} levels of its PV coefficients",
                                    where(*pv_owner), *levels.rbegin(), nlev));
    const long first = *levels.begin();
    if (first < 1) throw DataError(fmt::format("{}: model level {} is not positive", where(*pv_owner), first));
    const std::size_t n = static_cast<std::size_t>(nlev - first + 1);
    std::vector<double> t(n), q(n), u(n), v(n);
    for (const char* var : {"t", "u", "v", "q"}) {
        std::vector<long> lacking;
        for (long k = first; k <= nlev; ++k) {
            const double* x = f.get(LevelType::hybrid, static_cast<double>(k), var);
            if (!x) {
                lacking.push_back(k);
                continue;
            }
            const std::size_t i = static_cast<std::size_t>(k - first);
            (var[0] == 't' ? t : var[0] == 'u' ? u : var[0] == 'v' ? v : q)[i] = *x;
        }
        if (!lacking.empty()) {
            missing.push_back(fmt::format("{} at model levels {}", var, ranges_text(lacking)));
            ok = false;
        }
    }
    if (!ok) return std::nullopt;
    if (n < opt.min_levels) {
        missing.push_back(fmt::format("at least {} model levels (only {} present)", opt.min_levels, n));
        return std::nullopt;
    }
    const HybridColumn col =
        integrate_hybrid_column(*pv_owner->pv, std::exp(*lnsp), *zs, static_cast<int>(first), t, q);
    SiteProfile p;
    p.key = key;
    p.level_type = "hybrid";
    for (std::size_t i = n; i-- > 0;) {  // lowest model level first: increasing altitude
        const double h = geometric_from_geopotential_height_m(col.phi_full_m2_s2[i] / constants::g0_m_s2);
        p.levels.push_back({col.p_full_pa[i], h, u[i], v[i], t[i]});
    }
    return p;
}

}  // namespace

std::map<ProfileKey, std::vector<FieldValue>> group_by_key(const std::vector<FieldValue>& values) {
    std::map<ProfileKey, std::vector<FieldValue>> out;
    for (const auto& v : values) out[v.key].push_back(v);
    return out;
}

AssemblyResult assemble_profile(const ProfileKey& key, const std::vector<FieldValue>& values,
                                const AssembleOptions& options) {
    Family iso, hyb;
    for (const FieldValue& v : values) {
        if (!(v.key == key))
            throw DataError(fmt::format("{}: value of another profile given to the assembler", where(v)));
        Family& f = v.level_type == LevelType::isobaric ? iso : hyb;
        f.any = true;
        auto [it, inserted] = f.values.emplace(Slot{v.level_type, v.level, v.variable}, &v);
        if (!inserted && !same_value(it->second->value, v.value))
            throw DataError(fmt::format(
                "two different values for {} at {} of the {} profile based {} step {:g} h "
                "(member {}): {} in {} and {} in {}",
                v.variable, level_text(v.level_type, v.level), to_string(key.kind), format_iso8601(key.base_time),
                key.step_h, key.ensemble_number, it->second->value, where(*it->second), v.value, where(v)));
    }
    AssemblyResult r;
    std::vector<std::string> miss_iso, miss_hyb;
    if (hyb.any) {
        r.profile = assemble_hybrid(key, hyb, options, miss_hyb);
        if (r.profile) return r;
    }
    if (iso.any) {
        r.profile = assemble_isobaric(key, iso, options, miss_iso);
        if (r.profile) return r;
    }
    for (auto& m : miss_iso) r.missing.push_back(std::move(m));
    for (auto& m : miss_hyb) r.missing.push_back(std::move(m));
    if (r.missing.empty()) r.missing.push_back("any upper-air value");
    return r;
}

}  // namespace bdisp::ingest
