#include "synth/error_truth.hpp"

#include "core/error.hpp"

#include <fmt/core.h>

#include <algorithm>
#include <cmath>
#include <fstream>

namespace bdisp::synth {

const ErrorModelTruth& ErrorTruth::find(double lead_h, const std::string& variable) const {
    for (const auto& m : models)
        if (std::abs(m.lead_h - lead_h) < 1e-9 && m.variable == variable) return m;
    throw DataError(fmt::format("the error truth has no model for lead {} h and variable '{}'", lead_h, variable));
}

ErrorTruth ErrorTruth::defaults(const std::vector<long>& leads_h) {
    ErrorTruth t;
    for (long lead : leads_h) {
        const double l = static_cast<double>(lead);
        const double wind_rms_m_s = 1.3 + 0.085 * l;
        const double sigma_t_k = 0.5 + 0.012 * l;
        const double sigma_p_pa = 8.0 + 0.25 * l;
        t.models.push_back({l, "u", wind_rms_m_s * wind_rms_m_s / 2.0, 1500.0 + 10.0 * l});
        t.models.push_back({l, "v", wind_rms_m_s * wind_rms_m_s / 2.0, 1500.0 + 10.0 * l});
        t.models.push_back({l, "t", sigma_t_k * sigma_t_k, 1200.0 + 8.0 * l});
        t.models.push_back({l, "p", sigma_p_pa * sigma_p_pa, 3000.0 + 20.0 * l});
    }
    return t;
}

ErrorTruth ErrorTruth::read(const std::filesystem::path& path) {
    std::ifstream in(path);
    if (!in) throw DataError(fmt::format("cannot open the truth file {}", path.string()));
    nlohmann::json j;
    try {
        in >> j;
    } catch (const nlohmann::json::exception& e) {
        throw DataError(fmt::format("{} is not valid JSON: {}", path.string(), e.what()));
    }
    if (!j.is_object() || !j.contains("models") || !j["models"].is_array())
        throw DataError(fmt::format("{} has no 'models' array (the format of truth.json)", path.string()));
    ErrorTruth t;
    std::size_t index = 0;
    for (const auto& m : j["models"]) {
        auto fail = [&](const std::string& why) {
            throw DataError(fmt::format("{}: models[{}] {}", path.string(), index, why));
        };
        if (!m.is_object()) fail("is not an object");
        for (const char* key : {"lead_h", "variable", "r0", "z_m"})
            if (!m.contains(key)) fail(fmt::format("has no '{}'", key));
        ErrorModelTruth e;
        try {
            e.lead_h = m["lead_h"].get<double>();
            e.variable = m["variable"].get<std::string>();
            e.r0 = m["r0"].get<double>();
            e.z_m = m["z_m"].get<double>();
        } catch (const nlohmann::json::exception&) {
            fail("has a field of the wrong type");
        }
        if (std::find(error_variables.begin(), error_variables.end(), e.variable) == error_variables.end())
            fail(fmt::format("has variable '{}', not one of u, v, t, p", e.variable));
        if (!(e.r0 >= 0.0)) fail(fmt::format("has r0 = {}, which must be >= 0", e.r0));
        if (!(e.z_m > 0.0)) fail(fmt::format("has z_m = {}, which must be > 0", e.z_m));
        if (!(e.lead_h >= 0.0)) fail(fmt::format("has lead_h = {}, which must be >= 0", e.lead_h));
        t.models.push_back(e);
        ++index;
    }
    if (j.contains("time_correlation")) {
        const auto& tc = j["time_correlation"];
        auto fail = [&](const std::string& why) {
            throw DataError(fmt::format("{}: time_correlation {}", path.string(), why));
        };
        if (!tc.is_object()) fail("is not an object");
        try {
            t.time.independent = tc.value("independent", false);
            t.time.tau_h = tc.value("tau_h", t.time.tau_h);
            t.time.tau_base_h = tc.value("tau_base_h", t.time.tau_base_h);
        } catch (const nlohmann::json::exception&) {
            fail("has a field of the wrong type");
        }
        if (!(t.time.tau_h >= 0.0)) fail(fmt::format("has tau_h = {}, which must be >= 0", t.time.tau_h));
        if (!(t.time.tau_base_h >= 0.0))
            fail(fmt::format("has tau_base_h = {}, which must be >= 0", t.time.tau_base_h));
    }
    return t;
}

nlohmann::json ErrorTruth::models_json() const {
    nlohmann::json a = nlohmann::json::array();
    for (const auto& m : models) {
        const char* unit = m.variable == "t" ? "K2" : m.variable == "p" ? "Pa2" : "m2/s2";
        a.push_back({{"lead_h", m.lead_h}, {"variable", m.variable}, {"r0", m.r0}, {"z_m", m.z_m}, {"r0_unit", unit}});
    }
    return a;
}

nlohmann::json ErrorTruth::time_json() const {
    if (time.independent)
        return {{"independent", true},
                {"definition", "the errors of every forecast (base time, step, variable) are drawn independently"}};
    return {{"independent", false},
            {"tau_h", time.tau_h},
            {"tau_base_h", time.tau_base_h},
            {"definition",
             "corr(e(b, v), e(b', v')) = exp(-|v - v'|/tau_h) exp(-|b - b'|/tau_base_h) at a fixed altitude, same lead "
             "(b base time, v valid time); along a run exp(-dt/tau_h), between runs at one valid time "
             "exp(-db/tau_base_h)"}};
}

}  // namespace bdisp::synth
