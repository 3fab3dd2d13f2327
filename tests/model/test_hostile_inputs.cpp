// Hostile input for the model stage (hostile input, docs/hostile.md): values outside their physical
// ranges are refused with the field named, the integrator ends a run whose step collapses or whose
// step budget is spent, and no NaN leaves the simulator. Inputs are made at test time from the
// sample balloon and profile files of the repository.

#include "core/constants.hpp"
#include "core/datetime.hpp"
#include "core/error.hpp"
#include "core/physical_limits.hpp"
#include "model/ascent_simulator.hpp"
#include "model/atmosphere_field.hpp"
#include "model/balloon.hpp"
#include "model/profile_csv.hpp"
#include "model/standard_atmosphere.hpp"

#include <gtest/gtest.h>
#include <unistd.h>
#include <nlohmann/json.hpp>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>
#include <sstream>
#include <string>

using namespace bdisp;
using namespace bdisp::model;
namespace fs = std::filesystem;

namespace {

std::string sample_text() {
    std::ifstream in(fs::path(BDISP_SOURCE_DIR) / "samples/balloon-dtft1.json");
    std::stringstream ss;
    ss << in.rdbuf();
    return ss.str();
}

std::string error_of_text(const std::string& text) {
    try {
        parse_balloon(text, "hostile.json");
    } catch (const DataError& e) {
        return e.what();
    }
    return "";
}

double launch_time() { return static_cast<double>(parse_iso8601("2007-02-24T10:00Z", "test")); }

// A temporary file with `text`, removed with the object.
struct TempFile {
    fs::path path;
    TempFile(const std::string& name, const std::string& text)
        : path(fs::temp_directory_path() / ("bdisp-hostile-" + std::to_string(::getpid()) + "-" + name)) {
        std::ofstream(path) << text;
    }
    ~TempFile() { fs::remove(path); }
};

// The standard atmosphere with whatever the test wants in one quantity, behind the library API
// (no CSV check in between): what the integrator must survive on its own.
class RiggedField final : public AtmosphereField {
public:
    RiggedField(double u_m_s, double nan_above_m) : m_u(u_m_s), m_nan_above_m(nan_above_m) {}
    AtmosphereSample at(double, double, double altitude_m, double) const override {
        const AtmosphereState s = ussa1976(altitude_m);
        AtmosphereSample a{m_u, 0.0, s.temperature_k, s.pressure_pa, s.density_kg_m3};
        if (altitude_m > m_nan_above_m) a.temperature_k = std::numeric_limits<double>::quiet_NaN();
        return a;
    }

private:
    double m_u;
    double m_nan_above_m;
};

bool all_finite(const Trajectory& t) {
    for (const auto& p : t.points)
        for (double v : {p.time_s, p.altitude_m, p.lat_deg, p.lon_deg, p.v_east_m_s, p.v_up_m_s, p.t_air_k, p.p_air_pa,
                         p.t_gas_k, p.t_film_k, p.volume_m3, p.gas_mass_kg})
            if (!std::isfinite(v)) return false;
    return true;
}

}  // namespace

TEST(HostileBalloon, EveryNumericFieldOfTheSampleOutsideItsPhysicalRangeIsRefusedNamingIt) {
    const nlohmann::json sample = nlohmann::json::parse(sample_text());
    int n_fields = 0;
    for (const auto& [key, value] : sample.items()) {
        if (!value.is_number()) continue;
        ++n_fields;
        for (double bad : {1e300, -1e300}) {
            nlohmann::json j = sample;
            j[key] = bad;
            const std::string err = error_of_text(j.dump());
            EXPECT_NE(err.find("hostile.json"), std::string::npos) << key << " = " << bad << ": " << err;
            EXPECT_NE(err.find("'" + key + "'"), std::string::npos) << key << " = " << bad << ": " << err;
            EXPECT_NE(err.find("outside the physical range"), std::string::npos) << key << " = " << bad << ": " << err;
        }
    }
    EXPECT_EQ(n_fields, 21);  // every number of samples/balloon-dtft1.json
}

TEST(HostileBalloon, TinyMassesAndVolumesOfIssue16AreRefused) {
    const nlohmann::json sample = nlohmann::json::parse(sample_text());
    for (const char* key : {"film_mass_kg", "design_volume_m3", "gas_mass_kg"}) {
        nlohmann::json j = sample;
        j[key] = 1e-300;
        const std::string err = error_of_text(j.dump());
        EXPECT_NE(err.find(std::string("'") + key + "' is 1e-300"), std::string::npos) << err;
    }
}

TEST(HostileBalloon, NumberTooLargeForADoubleNamesTheFileAndTheField) {
    std::string text = sample_text();
    const std::string from = "\"design_volume_m3\": 296000.0";
    ASSERT_NE(text.find(from), std::string::npos);
    text.replace(text.find(from), from.size(), "\"design_volume_m3\": 1e999");
    const std::string err = error_of_text(text);
    EXPECT_NE(err.find("hostile.json: the field 'design_volume_m3' holds a number too large"), std::string::npos)
        << err;
}

TEST(HostileProfiles, WindProfileAt1e308IsRefusedNamingTheLineAndColumn) {
    const TempFile f("wind.csv", "altitude_m,u_m_s,v_m_s\n0,5,0\n30000,1e308,0\n");
    try {
        read_wind_profile_csv(f.path);
        FAIL() << "accepted";
    } catch (const DataError& e) {
        const std::string err = e.what();
        EXPECT_NE(err.find(f.path.string() + ":3: 'u_m_s' is 1e+308 m/s, outside the physical range -200 to 200 m/s"),
                  std::string::npos)
            << err;
    }
}

TEST(HostileProfiles, SiteProfileTemperaturePressureAndWindOutsideTheirRangesAreRefused) {
    const std::string head = "altitude_m,pressure_pa,temperature_k,u_m_s,v_m_s\n0,101325,288,1,1\n";
    struct Case {
        const char* row;
        const char* column;
    };
    for (const Case& c : {Case{"30000,1197,1000,1,1\n", "temperature_k"}, Case{"30000,-5,226,1,1\n", "pressure_pa"},
                          Case{"30000,1197,226,1,1e6\n", "v_m_s"}, Case{"1e9,1197,226,1,1\n", "altitude_m"}}) {
        const TempFile f("site.csv", head + c.row);
        try {
            read_site_profiles_csv(f.path);
            ADD_FAILURE() << c.row << " accepted";
        } catch (const DataError& e) {
            EXPECT_NE(std::string(e.what()).find(f.path.string() + ":3: '" + c.column + "'"), std::string::npos)
                << e.what();
        }
    }
    // The same values given to the field directly (the forecast path) are refused there too.
    SiteProfile p;
    p.levels = {{101325.0, 0.0, 1.0, 1.0, 288.0}, {1197.0, 30000.0, 1e6, 1.0, 226.0}};
    EXPECT_THROW(ProfileAtmosphereField({p}), DataError);
}

TEST(PhysicalRanges, ThePressureBoundIsTheRecordHighCarriedDownToTheLowestAltitude) {
    // Hydrostatic isothermal column from the record sea-level pressure down to the lowest altitude
    // accepted (docs/model.md section 3.1): p = p0 exp(g0 (0 - z_lo) / (R_air T)).
    const double depth_m = 0.0 - limits::altitude_m.lo;
    auto carried_down = [&](double t_k) {
        return limits::record_sea_level_pressure_pa *
               std::exp(constants::g0_m_s2 * depth_m / (constants::r_air_j_kg_k * t_k));
    };
    EXPECT_NEAR(carried_down(288.15), 122135.0, 1.0);  // a standard-temperature column
    const double bound_pa = carried_down(limits::record_high_column_temperature_k);
    EXPECT_NEAR(bound_pa, 125599.0, 1.0);
    // The bound holds it, rounded up by less than 1 kPa.
    EXPECT_GE(limits::pressure_pa.hi, bound_pa);
    EXPECT_LT(limits::pressure_pa.hi - bound_pa, 1000.0);
    // A record high at -1000 m is accepted in a profile; twice the record sea-level pressure is not.
    SiteProfile p;
    p.levels = {{bound_pa, -1000.0, 1.0, 1.0, 233.15}, {1197.0, 30000.0, 1.0, 1.0, 226.0}};
    EXPECT_NO_THROW(ProfileAtmosphereField({p}));
    p.levels[0].pressure_pa = 2.0 * limits::record_sea_level_pressure_pa;
    EXPECT_THROW(ProfileAtmosphereField({p}), DataError);
}

TEST(HostileIntegrator, AnAbsurdWindBehindTheApiEndsTheRunWithTheFieldNamedAndNoNaN) {
    const Balloon b = load_balloon(fs::path(BDISP_SOURCE_DIR) / "samples/balloon-dtft1.json");
    for (double u : {1e308, 1e6}) {
        const RiggedField atm(u, std::numeric_limits<double>::infinity());
        const Trajectory t = AscentSimulator(b, SimulationOptions{}).run(atm, launch_time());
        EXPECT_FALSE(t.complete) << u << ": " << t.stop_reason;
        EXPECT_NE(t.stop_reason.find("the flight stopped early: the atmosphere at 39.9300N 9.7000E, altitude 0 m: "
                                     "'u_m_s' is "),
                  std::string::npos)
            << t.stop_reason;
        EXPECT_TRUE(all_finite(t)) << u;
    }
}

TEST(HostileIntegrator, StepsShorterThanTheMinimumForTooManyStepsInARowEndTheRun) {
    const Balloon b = load_balloon(fs::path(BDISP_SOURCE_DIR) / "samples/balloon-dtft1.json");
    SimulationOptions o;
    o.min_step_s = 2.0 * o.max_step_s;  // every step is shorter than this
    const Trajectory t = AscentSimulator(b, o).run(StandardAtmosphereField{}, launch_time());
    EXPECT_FALSE(t.complete);
    EXPECT_NE(t.stop_reason.find("the integration step stayed below 60 s for more than 100 steps in a row"),
              std::string::npos)
        << t.stop_reason;
    EXPECT_EQ(t.n_steps, o.max_short_steps + 1);
}

TEST(HostileIntegrator, AFewShortStepsAtTightTolerancesDoNotEndTheRun) {
    // At 1e-10 the error control takes a few steps shorter than the minimum across the kinks of
    // the convection terms near lift-off (the LinCov finite-difference test flies at 1e-10), then
    // grows the step again: the flight completes and agrees with the default tolerance.
    const Balloon b = load_balloon(fs::path(BDISP_SOURCE_DIR) / "samples/balloon-dtft1.json");
    const Trajectory coarse = AscentSimulator(b, SimulationOptions{}).run(StandardAtmosphereField{}, launch_time());
    SimulationOptions o;
    o.abs_tol = o.rel_tol = 1e-10;
    const Trajectory fine = AscentSimulator(b, o).run(StandardAtmosphereField{}, launch_time());
    ASSERT_TRUE(coarse.complete) << coarse.stop_reason;
    ASSERT_TRUE(fine.complete) << fine.stop_reason;
    EXPECT_LT(fine.shortest_step_s, o.min_step_s);                     // the case this test is about
    EXPECT_NEAR(fine.float_altitude_m, coarse.float_altitude_m, 0.1);  // m
    std::printf("tolerance 1e-10: %zu steps, shortest %.3g s, float %.3f m (1e-7: %.3f m)\n", fine.n_steps,
                fine.shortest_step_s, fine.float_altitude_m, coarse.float_altitude_m);
}

TEST(HostileIntegrator, TheStepBudgetEndsTheRun) {
    const Balloon b = load_balloon(fs::path(BDISP_SOURCE_DIR) / "samples/balloon-dtft1.json");
    SimulationOptions o;
    o.max_steps = 50;
    const Trajectory t = AscentSimulator(b, o).run(StandardAtmosphereField{}, launch_time());
    EXPECT_FALSE(t.complete);
    EXPECT_NE(t.stop_reason.find("more than 50 steps"), std::string::npos) << t.stop_reason;
    EXPECT_EQ(t.n_steps, 51u);
}

TEST(HostileIntegrator, TheReferenceFlightStaysFarAboveTheMinimumStepAndWithinTheBudget) {
    const Balloon b = load_balloon(fs::path(BDISP_SOURCE_DIR) / "samples/balloon-dtft1.json");
    const SimulationOptions o;
    for (ThermalMode mode :
         {ThermalMode::full, ThermalMode::air}) {  // adiabatic: the gas cools, the sample stalls near 3 km
        SimulationOptions om = o;
        om.thermal = mode;
        const Trajectory t = AscentSimulator(b, om).run(StandardAtmosphereField{}, launch_time());
        ASSERT_TRUE(t.complete) << t.stop_reason;
        EXPECT_GT(t.shortest_step_s, 100.0 * o.min_step_s) << t.shortest_step_s;
        EXPECT_LT(t.n_steps, o.max_steps / 20) << t.n_steps;
        std::printf("thermal mode %d: %zu steps, shortest %.3g s\n", static_cast<int>(mode), t.n_steps,
                    t.shortest_step_s);
    }
}

TEST(HostileIntegrator, ANaNInTheAtmosphereNeverReachesTheTrajectory) {
    const Balloon b = load_balloon(fs::path(BDISP_SOURCE_DIR) / "samples/balloon-dtft1.json");
    const RiggedField atm(5.0, 10000.0);
    const Trajectory t = AscentSimulator(b, SimulationOptions{}).run(atm, launch_time());
    EXPECT_FALSE(t.complete);
    EXPECT_NE(t.stop_reason.find("'temperature_k' is nan K"), std::string::npos) << t.stop_reason;
    ASSERT_FALSE(t.points.empty());
    EXPECT_TRUE(all_finite(t));
    EXPECT_LE(t.points.back().altitude_m, 10000.0);
}
