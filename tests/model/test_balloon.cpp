#include "core/constants.hpp"
#include "core/error.hpp"
#include "model/balloon.hpp"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <filesystem>
#include <string>

using namespace bdisp;
using namespace bdisp::model;

namespace {

nlohmann::json minimal() {
    return {{"launch_lat_deg", 39.93},      {"launch_lon_deg", 9.70},    {"film_mass_kg", 900.0},
            {"design_volume_m3", 296000.0}, {"payload_mass_kg", 3193.0}, {"ballast_mass_kg", 400.0},
            {"gas_mass_kg", 792.0}};
}

std::string error_of(const nlohmann::json& j) {
    try {
        parse_balloon(j.dump(), "test.json");
    } catch (const DataError& e) {
        return e.what();
    }
    return "";
}

}  // namespace

TEST(Balloon, SampleIsADtft1LikeHeliumBalloonWithTenPercentFreeLift) {
    const Balloon b = load_balloon(std::filesystem::path(BDISP_SOURCE_DIR) / "samples/balloon-dtft1.json");
    EXPECT_DOUBLE_EQ(b.gas_mass_kg, 792.0);
    EXPECT_EQ(b.gas.name, "helium");
    EXPECT_DOUBLE_EQ(b.gas.r_j_kg_k, 2078.5);
    EXPECT_NEAR(b.launch_lat_deg, 39.93, 1e-12);
    EXPECT_NEAR(b.launch_lon_deg, 9.70, 1e-12);
    // Free lift by hand: 792 (2078.5/287.05287 - 1) = 4942.8 kg of lift for 4493 kg.
    EXPECT_NEAR(b.free_lift_frac(), (792.0 * (2078.5 / 287.05287 - 1.0) - 4493.0) / 4493.0, 1e-12);
    EXPECT_NEAR(b.free_lift_frac(), 0.10, 0.01);
}

TEST(Balloon, FreeLiftFractionGivesTheGasMass) {
    auto j = minimal();
    j.erase("gas_mass_kg");
    j["free_lift_frac"] = 0.10;
    const Balloon b = parse_balloon(j.dump(), "test.json");
    EXPECT_NEAR(b.gas_mass_kg, 1.1 * 4493.0 / (2078.5 / 287.05287 - 1.0), 1e-9);
    EXPECT_NEAR(b.free_lift_frac(), 0.10, 1e-12);
}

TEST(Balloon, ImpureHeliumIsAMoleFractionMixtureWithAir) {
    const LiftGas g = make_lift_gas("helium", 0.945);
    // M = 0.945 * 8314.32/2078.5 + 0.055 * 28.9644 kg/kmol.
    const double m = 0.945 * 8314.32 / 2078.5 + 0.055 * 28.9644;
    EXPECT_NEAR(g.r_j_kg_k, 8314.32 / m, 1e-9);
    EXPECT_NEAR(make_lift_gas("helium", 1.0).gamma(), (3121.5 + 2078.5) / 3121.5, 1e-12);
}

TEST(Balloon, EachBadFieldIsOneClearError) {
    auto neg = minimal();
    neg["payload_mass_kg"] = -1.0;
    EXPECT_NE(error_of(neg).find("'payload_mass_kg'"), std::string::npos) << error_of(neg);
    auto missing = minimal();
    missing.erase("film_mass_kg");
    EXPECT_NE(error_of(missing).find("'film_mass_kg' is missing"), std::string::npos) << error_of(missing);
    auto heavy = minimal();
    heavy["payload_mass_kg"] = 6000.0;
    EXPECT_NE(error_of(heavy).find("cannot lift off"), std::string::npos) << error_of(heavy);
    auto typo = minimal();
    typo["paylaod_mass_kg"] = 1.0;
    EXPECT_NE(error_of(typo).find("unknown field 'paylaod_mass_kg'"), std::string::npos) << error_of(typo);
    auto both = minimal();
    both["free_lift_frac"] = 0.1;
    EXPECT_NE(error_of(both).find("not both"), std::string::npos) << error_of(both);
    auto gas = minimal();
    gas["gas"] = "neon";
    EXPECT_NE(error_of(gas).find("'gas'"), std::string::npos) << error_of(gas);
    auto optics = minimal();
    optics["film_solar_absorptivity"] = 0.5;
    optics["film_solar_transmissivity"] = 0.6;
    EXPECT_NE(error_of(optics).find("exceeds 1"), std::string::npos) << error_of(optics);
    auto text = minimal();
    text["design_volume_m3"] = "big";
    EXPECT_NE(error_of(text).find("'design_volume_m3' must be a number"), std::string::npos) << error_of(text);
    EXPECT_NE(error_of(nlohmann::json::array()).find("JSON object"), std::string::npos);
    EXPECT_THROW(load_balloon("/nonexistent/balloon.json"), DataError);
}
