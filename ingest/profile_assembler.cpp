#include "ingest/profile_assembler.hpp"

#include "core/constants.hpp"
#include "core/error.hpp"
#include "ingest/hybrid_levels.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <map>
#include <set>
#include <string_view>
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

// The variable names point into the FieldValues, which outlive the Family.
using Slot = std::tuple<LevelType, double, std::string_view>;

// The values of one family of levels, sorted by slot, one per slot (the first given): a sorted
// vector rather than a map, since a lattice of sites assembles the same slots many times.
struct Family {
    std::vector<std::pair<Slot, const FieldValue*>> values;
    bool any = false;
    const double* get(LevelType t, double level, std::string_view var) const {
        const Slot key{t, level, var};
        auto it = std::lower_bound(values.begin(), values.end(), key,
                                   [](const auto& entry, const Slot& k) { return entry.first < k; });
        return it == values.end() || it->first != key ? nullptr : &it->second->value;
    }
};

// Sorts `f` by slot, keeps the first value given of each slot and returns the first value (in the
// order given, `values` from `base`) that differs from the one kept for its slot, or null.
const FieldValue* sort_family(Family& f, const FieldValue* base, const FieldValue** kept) {
    std::stable_sort(f.values.begin(), f.values.end(), [](const auto& a, const auto& b) { return a.first < b.first; });
    const FieldValue* conflict = nullptr;
    std::size_t out = 0;
    for (std::size_t i = 0; i < f.values.size(); ++i) {
        if (out > 0 && f.values[out - 1].first == f.values[i].first) {
            const FieldValue* first = f.values[out - 1].second;
            const FieldValue* v = f.values[i].second;
            if (!same_value(first->value, v->value) && (!conflict || v - base < conflict - base)) {
                conflict = v;
                *kept = first;
            }
            continue;
        }
        f.values[out++] = f.values[i];
    }
    f.values.resize(out);
    return conflict;
}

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
    bool any_level = false;  // and the lowest and highest model level numbers
    long lowest = 0, highest = 0;
    for (const auto& [slot, v] : f.values) {
        if (std::get<0>(slot) != LevelType::hybrid) continue;
        const long level = std::lround(std::get<1>(slot));
        lowest = any_level ? std::min(lowest, level) : level;
        highest = any_level ? std::max(highest, level) : level;
        any_level = true;
        if (v->pv) {
            if (!pv_owner)
                pv_owner = v;
            else if (pv_owner->pv != v->pv && *pv_owner->pv != *v->pv)  // shared arrays are equal
                throw DataError(fmt::format("the hybrid-level PV coefficients of {} and {} differ for the same profile",
                                            where(*pv_owner), where(*v)));
        }
    }
    const double* lnsp = f.get(LevelType::surface, 0.0, "lnsp");
    const double* zs = f.get(LevelType::surface, 0.0, "z");
    bool ok = true;
    if (!lnsp) missing.push_back("lnsp (surface)"), ok = false;
    if (!zs) missing.push_back("z (surface geopotential)"), ok = false;
    if (!any_level) {
        missing.push_back("t, u, v, q on model levels");
        return std::nullopt;
    }
    if (!pv_owner) {
        missing.push_back("the PV coefficients of the hybrid levels");
        return std::nullopt;
    }
    const int nlev = hybrid_level_count(*pv_owner->pv);
    if (highest > nlev)
        throw DataError(fmt::format("{}: model level {} is beyond the {} levels of its PV coefficients",
                                    where(*pv_owner), highest, nlev));
    const long first = lowest;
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
    const FieldValue* other = nullptr;  // the first value of another profile: what follows it is not read
    for (const FieldValue& v : values) {
        if (!(v.key == key)) {
            other = &v;
            break;
        }
        Family& f = v.level_type == LevelType::isobaric ? iso : hyb;
        f.any = true;
        f.values.emplace_back(Slot{v.level_type, v.level, v.variable}, &v);
    }
    // The first value that differs from an earlier one of its slot is the error, as values come.
    const FieldValue* kept_iso = nullptr;
    const FieldValue* kept_hyb = nullptr;
    const FieldValue* c_iso = sort_family(iso, values.data(), &kept_iso);
    const FieldValue* c_hyb = sort_family(hyb, values.data(), &kept_hyb);
    const bool iso_first = c_iso && (!c_hyb || c_iso < c_hyb);
    if (c_iso || c_hyb) {
        const FieldValue& v = iso_first ? *c_iso : *c_hyb;
        const FieldValue& first = iso_first ? *kept_iso : *kept_hyb;
        throw DataError(fmt::format(
            "two different values for {} at {} of the {} profile based {} step {:g} h "
            "(member {}): {} in {} and {} in {}",
            v.variable, level_text(v.level_type, v.level), to_string(key.kind), format_iso8601(key.base_time),
            key.step_h, key.ensemble_number, first.value, where(first), v.value, where(v)));
    }
    if (other) throw DataError(fmt::format("{}: value of another profile given to the assembler", where(*other)));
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
