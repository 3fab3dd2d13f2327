#include "core/error.hpp"
#include "report/geo_output.hpp"
#include "report/trajectory_writer.hpp"

#include <sstream>

#include "model/target_area.hpp"

#include <gtest/gtest.h>

#include <cmath>

using namespace bdisp::report;

namespace {
std::vector<GeoFeature> sample() {
    GeoFeature track{GeoFeature::Kind::line,
                     "predicted ascent",
                     {{39.93, 9.70, 0}, {40.0, 10.2, 15000}, {40.05, 10.9, 30000}},
                     {},
                     {}};
    track.properties["lead_h"] = 18;
    GeoFeature ellipse{GeoFeature::Kind::polygon,
                       "ellipse 30000 m",
                       {{40.0, 10.8, 30000}, {40.1, 10.9, 30000}, {40.0, 11.0, 30000}},
                       {},
                       {}};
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
    EXPECT_NE(k.find("<kml xmlns=\"http://www.opengis.net/kml/2.2\" "), std::string::npos);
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
    GeoFeature f{GeoFeature::Kind::line, "track", {{40.0, 9.7, 0}, {40.1, 9.9, 1000}}, {}, {}};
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
    write_trajectory_geojson(gj, pts, 0, "DTFT1", "a test & more");
    const auto j = nlohmann::json::parse(gj.str());
    ASSERT_EQ(j["features"].size(), 2u);
    EXPECT_EQ(j["features"][0]["geometry"]["coordinates"].size(), 3u);
    EXPECT_DOUBLE_EQ(j["features"][0]["geometry"]["coordinates"][2][0].get<double>(), 9.74);
    EXPECT_EQ(j["features"][0]["properties"]["description"], "a test & more");
    EXPECT_EQ(j["features"][1]["geometry"]["type"], "Point");
    EXPECT_DOUBLE_EQ(j["features"][1]["properties"]["time_s"].get<double>(), 120.0);
    std::ostringstream kml;
    write_trajectory_kml(kml, pts, 0, "DTFT1", "a test & more");
    const std::string k = kml.str();
    EXPECT_NE(k.find("<description>a test &amp; more</description>"), std::string::npos);
    EXPECT_NE(k.find("9.7400000,39.9500000,600.0"), std::string::npos);
    EXPECT_NE(k.find("<Point>"), std::string::npos);
}

// RFC 7946 section 3.1.9: a geometry that crosses the antimeridian is cut in two. The track of a
// drift from 179.5W to 180.3W (an unwrapped -180.3, as the simulator integrates it) and an ellipse
// around 180.1W.
TEST(Antimeridian, ALineIsCutWithTheCrossingInterpolatedAndEveryLongitudeWrapped) {
    const std::vector<GeoPoint> track{{-34.0, -179.5, 0.0}, {-34.2, -179.9, 10000.0}, {-34.4, -180.3, 20000.0}};
    const auto parts = split_at_antimeridian(track, false);
    ASSERT_EQ(parts.size(), 2u);
    ASSERT_EQ(parts[0].size(), 3u);
    ASSERT_EQ(parts[1].size(), 2u);
    // The cut at -180 is a quarter of the way from -179.9 to -180.3: latitude and altitude too.
    EXPECT_DOUBLE_EQ(parts[0][2].lon_deg, -180.0);
    EXPECT_NEAR(parts[0][2].lat_deg, -34.25, 1e-12);
    EXPECT_NEAR(parts[0][2].altitude_m, 12500.0, 1e-9);
    EXPECT_DOUBLE_EQ(parts[1][0].lon_deg, 180.0);
    EXPECT_DOUBLE_EQ(parts[1][0].lat_deg, parts[0][2].lat_deg);
    EXPECT_NEAR(parts[1][1].lon_deg, 179.7, 1e-12);
    // The same track in the 0..360 convention is cut the same way; one that does not cross is one part.
    const auto same =
        split_at_antimeridian({{-34.0, 180.5, 0.0}, {-34.2, 180.1, 10000.0}, {-34.4, 179.7, 20000.0}}, false);
    ASSERT_EQ(same.size(), 2u);
    EXPECT_DOUBLE_EQ(same[0].back().lon_deg, -180.0);
    EXPECT_EQ(split_at_antimeridian({{40.0, 9.7, 0.0}, {40.1, 370.2, 0.0}}, false).size(), 1u);
    EXPECT_NEAR(split_at_antimeridian({{40.0, 9.7, 0.0}, {40.1, 370.2, 0.0}}, false)[0][1].lon_deg, 10.2, 1e-12);
    EXPECT_DOUBLE_EQ(wrap_longitude_deg(180.0), -180.0);
    EXPECT_NEAR(wrap_longitude_deg(-180.26), 179.74, 1e-12);
    EXPECT_DOUBLE_EQ(wrap_longitude_deg(359.5), -0.5);
}

TEST(Antimeridian, AnEllipseAcrossItIsAValidMultiPolygonThatHoldsTheSamePoints) {
    // A 72-point circle of 0.3 degrees around (34S, 180.1W): 0.2 degrees of it east of the line.
    std::vector<GeoPoint> ring;
    for (int i = 0; i < 72; ++i) {
        const double a = 2.0 * M_PI * i / 72;
        ring.push_back({-34.0 + 0.3 * std::sin(a), -180.1 + 0.3 * std::cos(a), 30000.0});
    }
    GeoFeature f{GeoFeature::Kind::polygon, "ellipse", ring, {}, {}};
    const auto j = nlohmann::json::parse(to_geojson({f}));
    const auto& g = j["features"][0]["geometry"];
    ASSERT_EQ(g["type"], "MultiPolygon");
    ASSERT_EQ(g["coordinates"].size(), 2u);
    for (const auto& poly : g["coordinates"]) {
        const auto& r = poly[0];
        EXPECT_EQ(r.front(), r.back());
        for (const auto& p : r) {
            EXPECT_GE(p[0].get<double>(), -180.0);
            EXPECT_LE(p[0].get<double>(), 180.0);
        }
    }
    // Read back by the target-area reader (model/target_area): inside and outside as the circle.
    const auto area = bdisp::model::parse_target_area(j.dump(), "split ellipse");
    ASSERT_EQ(area.polygons.size(), 2u);
    EXPECT_TRUE(bdisp::model::contains(area, -34.0, 179.95));   // 0.05 degrees west of the centre
    EXPECT_TRUE(bdisp::model::contains(area, -34.0, -179.95));  // east of the line
    EXPECT_TRUE(bdisp::model::contains(area, -34.0, 179.65));   // 0.25 west of the centre
    EXPECT_FALSE(bdisp::model::contains(area, -34.0, 179.5));   // 0.4 west: outside
    EXPECT_FALSE(bdisp::model::contains(area, -34.0, -179.7));  // 0.4 east: outside
    EXPECT_FALSE(bdisp::model::contains(area, -33.6, 180.0));   // 0.4 north: outside
    // KML: one Polygon per side in a MultiGeometry.
    const std::string k = to_kml({f}, "split");
    EXPECT_NE(k.find("<MultiGeometry>"), std::string::npos);
    std::size_t n = 0;
    for (auto at = k.find("<Polygon>"); at != std::string::npos; at = k.find("<Polygon>", at + 1)) ++n;
    EXPECT_EQ(n, 2u);
}

TEST(MarkupEscape, EscapesTheCharactersThatBreakXmlOrHtmlTextAndQuotedAttributes) {
    // The one escape of KML and of the HTML report: & first (so that "&lt;" is not escaped twice).
    EXPECT_EQ(bdisp::report::markup_escape(R"(a<b>&"c" 30°N)"), "a&lt;b&gt;&amp;&quot;c&quot; 30°N");
    EXPECT_EQ(bdisp::report::markup_escape("&lt;"), "&amp;lt;");
    EXPECT_EQ(bdisp::report::markup_escape(""), "");
}

// The time of a track goes with its positions through the cut at the antimeridian: the cut point's
// instant is linear in longitude, like its latitude, and "times" has the shape of the coordinates.
TEST(Antimeridian, ATimedLineKeepsOneTimePerPositionAcrossTheCut) {
    const std::vector<GeoPoint> track{{-34.0, -179.5, 0.0}, {-34.2, -179.9, 10000.0}, {-34.4, -180.3, 20000.0}};
    const auto cut = bdisp::split_line_at_antimeridian(track, {1000.0, 1100.0, 1200.0});
    ASSERT_EQ(cut.parts.size(), 2u);
    ASSERT_EQ(cut.values.size(), 2u);
    ASSERT_EQ(cut.values[0].size(), cut.parts[0].size());
    ASSERT_EQ(cut.values[1].size(), cut.parts[1].size());
    EXPECT_NEAR(cut.values[0].back(), 1125.0, 1e-9);  // a quarter of the way from -179.9 to -180.3
    EXPECT_DOUBLE_EQ(cut.values[1].front(), cut.values[0].back());
    EXPECT_DOUBLE_EQ(cut.values[1].back(), 1200.0);
    EXPECT_THROW(bdisp::split_line_at_antimeridian(track, {1.0, 2.0}), bdisp::DataError);

    GeoFeature f{GeoFeature::Kind::line, "drift", track, {}, {1000.0, 1100.0, 1200.0}};
    const auto j = nlohmann::json::parse(to_geojson({f}));
    const auto& g = j["features"][0];
    ASSERT_EQ(g["geometry"]["type"], "MultiLineString");
    ASSERT_EQ(g["properties"]["times"].size(), 2u);
    for (std::size_t k = 0; k < 2; ++k)
        EXPECT_EQ(g["properties"]["times"][k].size(), g["geometry"]["coordinates"][k].size());
    EXPECT_EQ(g["properties"]["times"][0][0], "1970-01-01T00:16:40Z");
    EXPECT_EQ(g["properties"]["times"][0][2], "1970-01-01T00:18:45Z");
    const std::string k = to_kml({f}, "drift");
    EXPECT_NE(k.find("<gx:MultiTrack>"), std::string::npos) << k;
    EXPECT_NE(k.find("xmlns:gx=\"http://www.google.com/kml/ext/2.2\""), std::string::npos);
    EXPECT_NE(k.find("<when>1970-01-01T00:18:45Z</when>"), std::string::npos) << k;
}
