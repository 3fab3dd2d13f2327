#include "core/error.hpp"
#include "report/gnuplot.hpp"
#include "tests/support/cli.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <sstream>

using namespace bdisp::report;
namespace fs = std::filesystem;

namespace {
std::string slurp(const fs::path& p) {
    std::ifstream in(p, std::ios::binary);
    std::stringstream ss;
    ss << in.rdbuf();
    return ss.str();
}
Figure sample_figure() {
    Figure f;
    f.title = "R(dz) of the u error";
    f.x_label = "altitude difference (km)";
    f.y_label = "R (m^2/s^2)";
    Series s{"fit", {}, {}, "lines", "lw 2"};
    for (int i = 0; i <= 50; ++i) {
        s.x.push_back(i * 0.2);
        s.y.push_back(4.0 * std::exp(-i * 0.2 / 1.5));
    }
    f.series.push_back(s);
    f.series.push_back({"empirical", {0, 1, 2}, {4.1, 2.1, 1.1}, "points", "pt 7"});
    return f;
}
}  // namespace

TEST(Gnuplot, DrawsARealPngWithThePlottedSize) {
    const auto dir = bdisp::test::temp_dir("plot-png");
    Figure f = sample_figure();
    f.width_px = 640;
    f.height_px = 480;
    draw(f, dir / "acf.png");
    const std::string png = slurp(dir / "acf.png");
    ASSERT_GT(png.size(), 1000u);
    EXPECT_EQ(png.substr(0, 8), std::string("\x89PNG\r\n\x1a\n", 8));
    // IHDR: width and height, big-endian, at bytes 16..23.
    auto be32 = [&](std::size_t o) {
        return (static_cast<unsigned char>(png[o]) << 24) | (static_cast<unsigned char>(png[o + 1]) << 16) |
               (static_cast<unsigned char>(png[o + 2]) << 8) | static_cast<unsigned char>(png[o + 3]);
    };
    EXPECT_EQ(be32(16), 640u);
    EXPECT_EQ(be32(20), 480u);
}

TEST(Gnuplot, DrawsSvgWithLabelsAndMultiplot) {
    const auto dir = bdisp::test::temp_dir("plot-svg");
    draw({sample_figure(), sample_figure()}, Layout{1, 2, "two panels", 1000, 400}, dir / "two.svg");
    const std::string svg = slurp(dir / "two.svg");
    EXPECT_NE(svg.find("<svg"), std::string::npos);
    EXPECT_NE(svg.find("altitude difference (km)"), std::string::npos);
    EXPECT_NE(svg.find("two panels"), std::string::npos);
}

TEST(Gnuplot, RejectsUnknownExtensionAndEmptyFigure) {
    const auto dir = bdisp::test::temp_dir("plot-bad");
    EXPECT_THROW(draw(sample_figure(), dir / "x.jpg"), bdisp::DataError);
    Figure empty;
    EXPECT_THROW(draw(empty, dir / "x.png"), bdisp::DataError);
}
