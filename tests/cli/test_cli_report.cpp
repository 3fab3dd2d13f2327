// bdisp report: the HTML page opened in headless Chromium (Debian's chromium). The page must load
// without script errors, and the screenshot must show the track's colour where Web Mercator puts
// the trajectory's points and the ellipse's colour on the ellipse's ring; the expected pixels are
// computed here from the projection's closed form (EPSG:3857), not by Leaflet.

#include "tests/support/cli.hpp"

#include <gtest/gtest.h>
#include <png.h>
#include <nlohmann/json.hpp>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <regex>

using bdisp::test::run_bdisp;
using bdisp::test::slurp;
using bdisp::test::temp_dir;
namespace fs = std::filesystem;

namespace {

constexpr double pi = 3.14159265358979323846;

// A straight ascent at 5 m/s drifting east from Arbatax (Sardinia's east coast) over the sea.
fs::path write_trajectory(const fs::path& dir) {
    const fs::path p = dir / "traj.csv";
    std::ofstream out(p);
    out << "time_s,altitude_m,lat_deg,lon_deg,v_east_m_s,v_north_m_s,v_up_m_s,t_air_k,p_air_pa,gas_mass_kg,dvz_dp,dvz_"
           "dt,dvz_dm\n";
    for (int i = 0; i <= 600; ++i)
        out << 10.0 * i << "," << 50.0 * i << "," << 39.93 + 0.0004 * i << "," << 9.70 + 0.0023 * i
            << ",20,4,5,250,20000,792,-4e-5,0.01,0.002\n";
    return p;
}

fs::path write_models(const fs::path& dir) {
    const fs::path p = dir / "models.json";
    std::ofstream(p) << R"({"models": [{"lead_h": 18, "variable": "u", "r0": 4.0, "z_m": 1500},
       {"lead_h": 18, "variable": "v", "r0": 1.0, "z_m": 1500}, {"lead_h": 18, "variable": "t", "r0": 0.5, "z_m": 1000},
       {"lead_h": 18, "variable": "p", "r0": 100.0, "z_m": 3000}]})";
    return p;
}

std::string chromium() {
    for (const char* dir : {"/usr/bin", "/usr/local/bin"})
        for (const char* name : {"chromium", "chromium-browser"})
            if (fs::exists(fs::path(dir) / name)) return (fs::path(dir) / name).string();
    return {};
}

std::string run_shell(const std::string& cmd) {
    std::string out;
    FILE* pipe = ::popen(cmd.c_str(), "r");
    if (!pipe) return out;
    char buf[4096];
    std::size_t n = 0;
    while ((n = std::fread(buf, 1, sizeof buf, pipe)) > 0) out.append(buf, n);
    ::pclose(pipe);
    return out;
}

std::string chromium_command(const std::string& exe, const fs::path& profile, const std::string& what,
                             const std::string& url) {
    return "timeout 90 '" + exe +
           "' --headless --no-sandbox --disable-gpu --disable-quic --no-first-run --disable-background-networking "
           "--disable-component-update --disable-sync --hide-scrollbars --force-device-scale-factor=1 "
           "--window-size=1200,900 --virtual-time-budget=3000 --user-data-dir='" +
           profile.string() + "' " + what + " '" + url + "' 2>/dev/null";
}

struct Rgb {
    int r, g, b;
};

struct Image {
    int width = 0, height = 0;
    std::vector<unsigned char> rgba;
    Rgb at(int x, int y) const {
        const auto* p = &rgba[(static_cast<std::size_t>(y) * width + x) * 4];
        return {p[0], p[1], p[2]};
    }
};

Image read_png(const fs::path& path) {
    png_image img{};
    img.version = PNG_IMAGE_VERSION;
    Image out;
    if (!png_image_begin_read_from_file(&img, path.c_str())) return out;
    img.format = PNG_FORMAT_RGBA;
    out.width = static_cast<int>(img.width), out.height = static_cast<int>(img.height);
    out.rgba.resize(PNG_IMAGE_SIZE(img));
    if (!png_image_finish_read(&img, nullptr, out.rgba.data(), 0, nullptr)) out = {};
    return out;
}

bool near_colour(Rgb a, Rgb b, int tol) {
    return std::abs(a.r - b.r) <= tol && std::abs(a.g - b.g) <= tol && std::abs(a.b - b.b) <= tol;
}

/// Is a pixel of colour c within `radius` px of (x, y)?
bool colour_near(const Image& im, double x, double y, Rgb c, int radius) {
    for (int dy = -radius; dy <= radius; ++dy)
        for (int dx = -radius; dx <= radius; ++dx) {
            const int px = static_cast<int>(std::lround(x)) + dx, py = static_cast<int>(std::lround(y)) + dy;
            if (px >= 0 && py >= 0 && px < im.width && py < im.height && near_colour(im.at(px, py), c, 30)) return true;
        }
    return false;
}

/// Web Mercator (EPSG:3857) world pixel of (lat, lon) at zoom z, 256 px tiles.
std::pair<double, double> world_px(double lat, double lon, double zoom) {
    const double size = 256.0 * std::pow(2.0, zoom);
    const double phi = lat * pi / 180.0;
    return {size * (lon + 180.0) / 360.0, size * (0.5 - std::log(std::tan(pi / 4 + phi / 2)) / (2 * pi))};
}

}  // namespace

TEST(CliReport, HelpAndBadOutputName) {
    const auto help = run_bdisp("report --help");
    EXPECT_EQ(help.exit_code, 0);
    EXPECT_NE(help.out.find("--disperse"), std::string::npos);
    const auto bad = run_bdisp("report --disperse x --out report.pdf");
    EXPECT_EQ(bad.exit_code, 2) << bad.err;
    EXPECT_NE(bad.err.find("bdisp report: --out report.pdf"), std::string::npos) << bad.err;
    const auto missing = run_bdisp("report --disperse /nonexistent-folder --out r.html");
    EXPECT_EQ(missing.exit_code, 1) << missing.err;
    EXPECT_NE(missing.err.find("/nonexistent-folder/summary.json"), std::string::npos) << missing.err;
}

TEST(CliReport, PageLoadsInChromiumAndDrawsTheTrackAndEllipsesWhereMercatorPutsThem) {
    const auto dir = temp_dir("cli-report");
    const auto traj = write_trajectory(dir);
    const auto models = write_models(dir);
    const auto d =
        run_bdisp("disperse --method eq10 --trajectory '" + traj.string() + "' --models '" + models.string() +
                  "' --lead 18 --altitudes 10000,20000,30000 --no-plots --out '" + (dir / "disp").string() + "'");
    ASSERT_EQ(d.exit_code, 0) << d.err;
    const fs::path html = dir / "report.html";
    const auto r = run_bdisp("report --disperse '" + (dir / "disp").string() + "' --trajectory '" + traj.string() +
                             "' --out '" + html.string() + "'");
    ASSERT_EQ(r.exit_code, 0) << r.err;
    const std::string page = slurp(html);
    // Self-contained: no script, style or image is fetched from anywhere.
    EXPECT_EQ(page.find("<script src"), std::string::npos);
    EXPECT_EQ(page.find("<link"), std::string::npos);
    EXPECT_EQ(page.find("url(images/"), std::string::npos);
    EXPECT_NE(page.find("Leaflet 1.9.4"), std::string::npos);
    // Sardinia's coast is in the box: GSHHG gave pieces.
    EXPECT_EQ(r.out.find(" 0 coastline pieces"), std::string::npos) << r.out;
    const auto again = run_bdisp("report --disperse '" + (dir / "disp").string() + "' --trajectory '" + traj.string() +
                                 "' --out '" + html.string() + "'");
    EXPECT_EQ(again.exit_code, 1);
    EXPECT_NE(again.err.find("--force"), std::string::npos) << again.err;

    const std::string exe = chromium();
    if (exe.empty()) GTEST_SKIP() << "chromium is not installed (./run installs it): the page was not opened";
    const std::string url = "file://" + html.string() + "?offline";
    const std::string dom = run_shell(chromium_command(exe, temp_dir("chromium-profile"), "--dump-dom", url));
    std::smatch m;
    ASSERT_TRUE(std::regex_search(dom, m, std::regex("<body([^>]*)>"))) << dom.substr(0, 2000);
    const std::string body = m[1];
    EXPECT_EQ(body.find("data-bdisp-errors"), std::string::npos) << body;
    ASSERT_NE(body.find("data-bdisp-status=\"ok\""), std::string::npos) << body;
    ASSERT_TRUE(std::regex_search(body, m, std::regex("data-bdisp-view=\"([^\"]*)\"")));
    std::string view_text = m[1];
    for (std::size_t p = view_text.find("&quot;"); p != std::string::npos; p = view_text.find("&quot;"))
        view_text.replace(p, 6, "\"");
    const auto view = nlohmann::json::parse(view_text);

    const fs::path shot = dir / "shot.png";
    run_shell(chromium_command(exe, temp_dir("chromium-profile"), "--screenshot='" + shot.string() + "'", url));
    const Image im = read_png(shot);
    ASSERT_EQ(im.width, 1200) << "no screenshot at " << shot;
    ASSERT_EQ(im.height, 900);

    const double zoom = view["zoom"], left = view["left"], top = view["top"], width = view["width"],
                 height = view["height"];
    const auto [cx, cy] = world_px(view["lat"], view["lng"], zoom);
    auto screen = [&](double lat, double lon) {
        const auto [wx, wy] = world_px(lat, lon, zoom);
        return std::pair{left + width / 2 + wx - cx, top + height / 2 + wy - cy};
    };
    // The track: #e6007e at the projected points (labels and markers may hide a few).
    const Rgb track{0xe6, 0x00, 0x7e}, red{0xd6, 0x27, 0x28};
    int hit = 0, tried = 0;
    for (int i = 0; i <= 600; i += 15) {
        const auto [x, y] = screen(39.93 + 0.0004 * i, 9.70 + 0.0023 * i);
        ASSERT_TRUE(x > left && x < left + width && y > top && y < top + height) << "point " << i << " off the map";
        ++tried;
        hit += colour_near(im, x, y, track, 2) ? 1 : 0;
    }
    EXPECT_GE(hit, tried * 8 / 10) << hit << " of " << tried << " track points show the track colour";
    // ... and nowhere far from the track: 25 px north and south of it, none.
    int stray = 0;
    for (int i = 0; i <= 600; i += 15) {
        const auto [x, y] = screen(39.93 + 0.0004 * i, 9.70 + 0.0023 * i);
        stray += colour_near(im, x, y - 25, track, 2) ? 1 : 0;
        stray += colour_near(im, x, y + 25, track, 2) ? 1 : 0;
    }
    EXPECT_EQ(stray, 0);
    // The 30 km ellipse's ring from the summary, in #d62728.
    const auto summary = nlohmann::json::parse(slurp(dir / "disp" / "summary.json"));
    const auto& row = summary["rows"][2];
    const double a = row["ellipse"]["semi_major_m"], b = row["ellipse"]["semi_minor_m"],
                 az = row["ellipse"]["azimuth_deg"];
    const double lat0 = row["lat_deg"], lon0 = row["lon_deg"];
    int ring_hit = 0;
    for (int k = 0; k < 36; ++k) {
        const double t = 2 * pi * k / 36, azr = az * pi / 180;
        // major axis along azimuth az (clockwise from north): east = a cos t sin az + b sin t cos az, ...
        const double east = a * std::cos(t) * std::sin(azr) + b * std::sin(t) * std::cos(azr);
        const double north = a * std::cos(t) * std::cos(azr) - b * std::sin(t) * std::sin(azr);
        const double m_per_deg_lat = pi / 180 * 6371008.8, m_per_deg_lon = m_per_deg_lat * std::cos(lat0 * pi / 180);
        const auto [x, y] = screen(lat0 + north / m_per_deg_lat, lon0 + east / m_per_deg_lon);
        ring_hit += colour_near(im, x, y, red, 3) ? 1 : 0;
    }
    EXPECT_GE(ring_hit, 28) << ring_hit << " of 36 ring points show the ellipse colour";
}

// dispersion.png is a map: Sardinia's coast (GSHHG, drawn in #a6761d) runs north-south through
// Arbatax, the launch (the green triangle), with land to the west and the Tyrrhenian Sea to the
// east, where the balloon drifts. So coast pixels lie west of the launch marker and none east of
// it beyond the coast's few kilometres.
TEST(CliReport, DispersionPngIsAMapWithTheCoastWhereItIs) {
    const auto dir = temp_dir("cli-dispersion-png");
    const auto traj = write_trajectory(dir);
    const auto models = write_models(dir);
    const auto d =
        run_bdisp("disperse --method eq10 --trajectory '" + traj.string() + "' --models '" + models.string() +
                  "' --lead-h 18 --altitudes-m 10000,20000,30000 --out '" + (dir / "disp").string() + "'");
    ASSERT_EQ(d.exit_code, 0) << d.err;
    const Image im = read_png(dir / "disp" / "dispersion.png");
    ASSERT_GT(im.width, 0);
    // The launch marker: the top-most cluster of its green (the key's sample of it is at the bottom;
    // the wind-only ellipse's green differs by ~20 per channel).
    const Rgb launch{0x1a, 0x96, 0x41}, coast{0xa6, 0x76, 0x1d};
    int top = im.height;
    for (int y = 0; y < im.height && top == im.height; ++y)
        for (int x = 0; x < im.width; ++x)
            if (near_colour(im.at(x, y), launch, 6)) {
                top = y;
                break;
            }
    ASSERT_LT(top, im.height) << "no launch marker";
    double sx = 0, sy = 0;
    int n = 0;
    for (int y = top; y < std::min(im.height, top + 30); ++y)
        for (int x = 0; x < im.width; ++x)
            if (near_colour(im.at(x, y), launch, 6)) sx += x, sy += y, ++n;
    const double lx = sx / n, ly = sy / n;
    // Coast pixels above the key (below the map, two rows; its launch sample is the bottom-most green).
    int bottom = 0;
    for (int y = im.height - 1; y >= 0 && bottom == 0; --y)
        for (int x = 0; x < im.width; ++x)
            if (near_colour(im.at(x, y), launch, 6)) {
                bottom = y;
                break;
            }
    ASSERT_GT(bottom, ly + 100) << "no key below the map";
    int west = 0, east = 0, rows_of_coast = 0;
    const int key_top = bottom - 60;
    for (int y = 0; y < key_top; ++y) {
        bool row = false;
        for (int x = 0; x < im.width; ++x) {
            if (!near_colour(im.at(x, y), coast, 10)) continue;
            row = true;
            if (x < lx - 3) ++west;
            if (x > lx + 80 && ++east <= 3) std::cerr << "coast-coloured pixel east at " << x << "," << y << "\n";
        }
        rows_of_coast += row;
    }
    std::cerr << "launch marker at " << lx << "," << ly << "; coast pixels west " << west << ", east " << east
              << ", rows " << rows_of_coast << "\n";
    EXPECT_GT(west, 100) << "the coast of Sardinia is west of the launch";
    EXPECT_EQ(east, 0) << "no coast east of Arbatax within the map";
    EXPECT_GT(rows_of_coast, key_top / 4) << "the coast runs north-south through the map";
}

// The sensitivity plot's log axis reads as powers of ten: in the SVG (the same script as the PNG)
// the tick labels of -dVz/dp are "10" with a raised exponent, consecutive decades; the next
// panels, linear, keep plain numbers (the format does not leak from one panel into the next).
TEST(CliReport, SensitivityLogAxisReadsAsPowersOfTen) {
    const auto dir = temp_dir("cli-sensitivity-svg");
    const auto r = run_bdisp(
        "plot sensitivity --balloon '" + (fs::path(BDISP_SOURCE_DIR) / "samples" / "balloon-dtft1.json").string() +
        "' --launch 2007-02-24T06:00Z --standard-atmosphere --out '" + (dir / "s.svg").string() + "'");
    ASSERT_EQ(r.exit_code, 0) << r.err;
    const std::string svg = slurp(dir / "s.svg");
    const std::regex power(R"(>10</tspan><tspan[^>]*dy="-[0-9.]+px">(-?[0-9]+)</tspan>)");
    std::vector<int> exponents;
    for (auto it = std::sregex_iterator(svg.begin(), svg.end(), power); it != std::sregex_iterator(); ++it)
        exponents.push_back(std::stoi((*it)[1].str()));
    ASSERT_GE(exponents.size(), 3u) << "no power-of-ten tick labels";
    for (std::size_t i = 1; i < exponents.size(); ++i) EXPECT_EQ(exponents[i], exponents[i - 1] + 1);
    EXPECT_NE(svg.find(">-0.4</tspan>"), std::string::npos) << "dVz/dT's linear ticks";
}
