#include "report/geo_output.hpp"
#include "report/trajectory_writer.hpp"

#include <sstream>

#include <gtest/gtest.h>

using namespace bdisp::report;

namespace {
std::vector<GeoFeature> sample() {
    GeoFeature track{GeoFeature::Kind::line, "predicted ascent", {{39.93, 9.70, 0}, {40.0, 10.2, 15000}, {40.05, 10.9, 30000}}, {}};
    track.properties["lead_h"] = 18;
    GeoFeature ellipse{GeoFeature::Kind::polygon, "ellipse 30000 m", {{40.0, 10.8, 30000}, {40.1, 10.9, 30000}, {40.0, 11.0, 30000}}, {}};
    ellipse.properties["probability"] = 0.997;
    return {track, ellipse};
}
}  // namespace

TEST(GeoJson, PositionsAreLonLatAltitudeAndRingsAreClosed) {
    const auto j = nlohmann::json::parse(to_geojson(sample()));
    EXPECT_EQ(j["type"], "FeatureCollection");
    const auto& line = j["features"][0]["geometry"];
    EXPECT_EQ(line["type"], "LineString");
    EXPECT_DOUBLE_EQ(line["coordinates"][2][0].get<double>(), 10.9);  // longitude first (RFC 7946)
    EXPECT_DOUBLE_EQ(line["coordinates"][2][1].get<double>(), 40.05);
    EXPECT_DOUBLE_EQ(line["coordinates"][2][2].get<double>(), 30000.0);
    const auto& ring = j["features"][1]["geometry"]["coordinates"][0];
    EXPECT_EQ(ring.size(), 4u);
    EXPECT_EQ(ring.front(), ring.back());
    EXPECT_EQ(j["features"][1]["properties"]["probability"], 0.997);
}

TEST(Kml, HasAbsoluteAltitudesAndClosedRings) {
    const std::string k = to_kml(sample(), "DTFT <test> & co");
    EXPECT_NE(k.find("<kml xmlns=\"http://www.opengis.net/kml/2.2\">"), std::string::npos);
    EXPECT_NE(k.find("<altitudeMode>absolute</altitudeMode>"), std::string::npos);
    EXPECT_NE(k.find("9.7000000,39.9300000,0.0"), std::string::npos);
    EXPECT_NE(k.find("DTFT &lt;test&gt; &amp; co"), std::string::npos);
    // The ring ends with its first point.
    const auto ring = k.find("<LinearRing><coordinates>");
    ASSERT_NE(ring, std::string::npos);
    const auto end = k.find("</coordinates>", ring);
    const std::string coords = k.substr(ring + 25, end - ring - 25);
    EXPECT_EQ(coords.substr(0, 10), coords.substr(coords.rfind(' ') + 1, 10));
}

TEST(Kml, ADescriptionPropertyIsThePlacemarksDescriptionNotExtendedData) {
    GeoFeature f{GeoFeature::Kind::line, "track", {{40.0, 9.7, 0}, {40.1, 9.9, 1000}}, {}};
    f.properties["description"] = "lead 18 h <run 00Z>";
    const std::string k = to_kml({f}, "doc");
    EXPECT_NE(k.find("<description>lead 18 h &lt;run 00Z&gt;</description>"), std::string::npos) << k;
    EXPECT_EQ(k.find("<ExtendedData>"), std::string::npos) << k;
    f.properties["lead_h"] = 18;
    const std::string k2 = to_kml({f}, "doc");
    EXPECT_NE(k2.find("<Data name=\"lead_h\"><value>18</value></Data>"), std::string::npos) << k2;
    EXPECT_EQ(k2.find("<Data name=\"description\">"), std::string::npos) << k2;
}

TEST(TrajectoryWriter, GeoJsonAndKmlCarryEveryPointAndTheLastPoint) {
    std::vector<bdisp::model::TrajectoryPoint> pts(3);
    for (int i = 0; i < 3; ++i) {
        pts[i].time_s = 60.0 * i;
        pts[i].lat_deg = 39.93 + 0.01 * i;
        pts[i].lon_deg = 9.70 + 0.02 * i;
        pts[i].altitude_m = 300.0 * i;
    }
    std::ostringstream gj;
    write_trajectory_geojson(gj, pts, "DTFT1", "a test & more");
    const auto j = nlohmann::json::parse(gj.str());
    ASSERT_EQ(j["features"].size(), 2u);
    EXPECT_EQ(j["features"][0]["geometry"]["coordinates"].size(), 3u);
    EXPECT_DOUBLE_EQ(j["features"][0]["geometry"]["coordinates"][2][0].get<double>(), 9.74);
    EXPECT_EQ(j["features"][0]["properties"]["description"], "a test & more");
    EXPECT_EQ(j["features"][1]["geometry"]["type"], "Point");
    EXPECT_DOUBLE_EQ(j["features"][1]["properties"]["time_s"].get<double>(), 120.0);
    std::ostringstream kml;
    write_trajectory_kml(kml, pts, "DTFT1", "a test & more");
    const std::string k = kml.str();
    EXPECT_NE(k.find("<description>a test &amp; more</description>"), std::string::npos);
    EXPECT_NE(k.find("9.7400000,39.9500000,600.0"), std::string::npos);
    EXPECT_NE(k.find("<Point>"), std::string::npos);
}
