// bdisp report: the HTML page opened in headless Chromium (Debian's chromium). The page must load
// without script errors, and the screenshot must show the track's colour where Web Mercator puts
// the trajectory's points, the ellipse's colour on the ellipse's ring, the launch and predicted-point
// markers and the target area's outline; the expected pixels are computed here from the projection's
// closed form (EPSG:3857), not by Leaflet. Then the page's tables and chart against the files they
// come from (sigma.csv, verify.json, coverage.json), and the PNG maps' coast and titles.

#include "tests/support/cli.hpp"
#include "tests/support/target_square.hpp"
#include "tests/support/verify_archive.hpp"

#include <gtest/gtest.h>
#include <png.h>
#include <nlohmann/json.hpp>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <regex>
#include <string_view>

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

std::string q(const fs::path& p) { return "'" + p.string() + "'"; }

/// Standard base64 (RFC 4648) of a file's bytes: the page's data: URIs must hold exactly them.
std::string base64_of(const std::string& bytes) {
    static constexpr char table[] = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    std::string out;
    unsigned buffer = 0;
    int bits = 0;
    for (unsigned char c : bytes) {
        buffer = (buffer << 8) | c, bits += 8;
        while (bits >= 6) out += table[(buffer >> (bits -= 6)) & 63];
    }
    if (bits > 0) out += table[(buffer << (6 - bits)) & 63];
    while (out.size() % 4 != 0) out += '=';
    return out;
}

/// The cells' text of each row of the HTML table with the id given (header row left out).
std::vector<std::vector<std::string>> table_rows(const std::string& page, const std::string& id) {
    std::vector<std::vector<std::string>> rows;
    const auto begin = page.find("<table id=\"" + id + "\">");
    if (begin == std::string::npos) return rows;
    const std::string table = page.substr(begin, page.find("</table>", begin) - begin);
    const std::regex row("<tr>(.*?)</tr>"), cell("<td>(.*?)</td>");
    for (auto r = std::sregex_iterator(table.begin(), table.end(), row); r != std::sregex_iterator(); ++r) {
        const std::string text = (*r)[1];
        std::vector<std::string> cells;
        for (auto c = std::sregex_iterator(text.begin(), text.end(), cell); c != std::sregex_iterator(); ++c)
            cells.push_back((*c)[1]);
        if (!cells.empty()) rows.push_back(cells);
    }
    return rows;
}

/// The numbers in a cell's text ("0.889 [0.708&ndash;0.976]" -> 0.889, 0.708, 0.976).
std::vector<double> numbers_in(std::string text) {
    for (std::size_t p = text.find("&ndash;"); p != std::string::npos; p = text.find("&ndash;"))
        text.replace(p, 7, " ");
    std::vector<double> v;
    const std::regex number(R"([-+]?[0-9]*\.?[0-9]+(?:[eE][-+]?[0-9]+)?)");
    for (auto it = std::sregex_iterator(text.begin(), text.end(), number); it != std::sregex_iterator(); ++it)
        v.push_back(std::stod((*it)[0]));
    return v;
}

/// The sample balloon flown by LinCov (disperse) or re-flown (montecarlo) on the Arbatax wind profile
/// and the standard atmosphere, launch 2007-02-24 10 UTC, with the error models of write_models.
std::string sample_flight(const fs::path& models) {
    const std::string src = BDISP_SOURCE_DIR;
    return " --models " + q(models) + " --lead-h 18 --balloon '" + src +
           "/samples/balloon-dtft1.json' --launch 2007-02-24T10:00Z --wind-profile '" + src +
           "/samples/wind-profile-arbatax.csv' ";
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
    // A target area north of the track's middle, clear of the track and the ellipses.
    const double t_lat = 40.45, t_lon = 10.3, t_half_lat = 0.08, t_half_lon = 0.12;
    const auto target = bdisp::test::write_target_square(dir, "target.geojson", t_lat, t_lon, t_half_lat, t_half_lon);
    const auto r = run_bdisp("report --disperse '" + (dir / "disp").string() + "' --trajectory '" + traj.string() +
                             "' --target " + q(target) + " --out '" + html.string() + "'");
    ASSERT_EQ(r.exit_code, 0) << r.err;
    EXPECT_NE(r.out.find(", target area"), std::string::npos) << r.out;
    const std::string page = slurp(html);
    // The marker at the highest altitude is the predicted point, not a target.
    EXPECT_NE(page.find("\"predicted_label\":\"predicted point at 30 km\""), std::string::npos);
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
    // The launch marker (green) at the trajectory's first point, the predicted point (blue) at the
    // 30 km row's position; markers are 7 px discs.
    const auto [lx, ly] = screen(39.93, 9.70);
    EXPECT_TRUE(colour_near(im, lx, ly, Rgb{0x1a, 0x96, 0x41}, 2)) << "no launch marker at " << lx << "," << ly;
    const auto [px, py] = screen(lat0, lon0);
    EXPECT_TRUE(colour_near(im, px, py, Rgb{0x2c, 0x7b, 0xb6}, 2)) << "no predicted point at " << px << "," << py;
    // The target area's outline (#ff7f00) along the square's four edges, none at its centre.
    const Rgb orange{0xff, 0x7f, 0x00};
    int edge_hit = 0;
    for (int k = 1; k < 10; ++k) {
        const double f = -1.0 + 2.0 * k / 10;
        for (const auto& [la, lo] : {std::pair{t_lat - t_half_lat, t_lon + f * t_half_lon},
                                     {t_lat + t_half_lat, t_lon + f * t_half_lon},
                                     {t_lat + f * t_half_lat, t_lon - t_half_lon},
                                     {t_lat + f * t_half_lat, t_lon + t_half_lon}}) {
            const auto [x, y] = screen(la, lo);
            edge_hit += colour_near(im, x, y, orange, 2) ? 1 : 0;
        }
    }
    EXPECT_GE(edge_hit, 34) << edge_hit << " of 36 points of the target's edges show its colour";
    const auto [tx, ty] = screen(t_lat, t_lon);
    EXPECT_FALSE(colour_near(im, tx, ty, orange, 2)) << "the target's outline at its centre";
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

// The sigma(h) chart of report.html is sigma.csv drawn to scale: every vertex of its sigma_E and
// sigma_N lines lies where the chart's own tick labels (km) put the CSV's values, and there is one
// vertex per CSV row, in order.
TEST(CliReport, SigmaChartDrawsSigmaCsvOnItsAxes) {
    const auto dir = temp_dir("cli-report-sigma");
    const auto traj = write_trajectory(dir);
    const auto d = run_bdisp("disperse --method eq10 --trajectory " + q(traj) + " --models " + q(write_models(dir)) +
                             " --lead-h 18 --altitudes-m 10000,20000,30000 --no-plots --out " + q(dir / "disp"));
    ASSERT_EQ(d.exit_code, 0) << d.err;
    const auto r = run_bdisp("report --disperse " + q(dir / "disp") + " --trajectory " + q(traj) +
                             " --coastlines none --out " + q(dir / "r.html"));
    ASSERT_EQ(r.exit_code, 0) << r.err;
    const std::string page = slurp(dir / "r.html");
    // sigma.csv by column name.
    std::ifstream csv(dir / "disp" / "sigma.csv");
    std::string line;
    ASSERT_TRUE(std::getline(csv, line));
    std::vector<std::string> header;
    for (std::stringstream ss(line); std::getline(ss, line, ',');) header.push_back(line);
    auto col = [&](const char* name) {
        return static_cast<std::size_t>(std::find(header.begin(), header.end(), name) - header.begin());
    };
    const std::size_t c_alt = col("altitude_m"), c_e = col("sigma_east_m"), c_n = col("sigma_north_m");
    ASSERT_LT(std::max({c_alt, c_e, c_n}), header.size());
    std::vector<std::array<double, 3>> rows;
    while (std::getline(csv, line)) {
        std::vector<double> v;
        for (std::stringstream ss(line); std::getline(ss, line, ',');) v.push_back(std::atof(line.c_str()));
        rows.push_back({v[c_alt] / 1000, v[c_e] / 1000, v[c_n] / 1000});
    }
    ASSERT_GT(rows.size(), 100u);
    // The axes from the tick labels: pixel = a + b * km, from the first and last label.
    auto ticks = [&](const char* cls, const char* coord) {
        std::vector<std::pair<double, double>> t;  // (pixel, value)
        const std::regex re(std::string("<text class=\"") + cls +
                            "\" x=\"([-0-9.]+)\" y=\"([-0-9.]+)\"[^>]*>([-0-9.e]+)</text>");
        for (auto it = std::sregex_iterator(page.begin(), page.end(), re); it != std::sregex_iterator(); ++it)
            t.emplace_back(std::stod((*it)[std::string_view(coord) == "x" ? 1 : 2]), std::stod((*it)[3]));
        return t;
    };
    const auto xt = ticks("x-tick", "x"), yt = ticks("y-tick", "y");
    ASSERT_GE(xt.size(), 3u);
    ASSERT_GE(yt.size(), 3u);
    const double bx = (xt.back().first - xt.front().first) / (xt.back().second - xt.front().second),
                 ax = xt.front().first - bx * xt.front().second;
    const double by = (yt.back().first - yt.front().first) / (yt.back().second - yt.front().second),
                 ay = yt.front().first - by * yt.front().second;
    EXPECT_GT(bx, 0.0);
    EXPECT_LT(by, 0.0) << "altitude grows upwards";
    // The top tick is at least the highest altitude, the right-most at least the largest sigma.
    EXPECT_GE(yt.back().second, rows.back()[0]);
    for (int k = 0; k < 2; ++k) {
        const std::string series = k == 0 ? "sigma_east" : "sigma_north";
        // Found by hand, not by std::regex: libstdc++'s matcher recurses once per character, and
        // the points attribute (thousands of characters) overflows the stack under AddressSanitizer.
        const auto element = page.find("<polyline data-series=\"" + series + "\"");
        ASSERT_NE(element, std::string::npos) << series;
        const auto attribute = page.find(" points=\"", element), end_of_element = page.find('>', element);
        ASSERT_LT(attribute, end_of_element) << series;
        const auto begin = attribute + std::string_view(" points=\"").size();
        std::vector<std::pair<double, double>> pts;
        std::stringstream ss(page.substr(begin, page.find('"', begin) - begin));
        for (std::string xy; ss >> xy;) {
            const auto comma = xy.find(',');
            pts.emplace_back(std::stod(xy.substr(0, comma)), std::stod(xy.substr(comma + 1)));
        }
        ASSERT_EQ(pts.size(), rows.size()) << series;
        int off = 0;
        for (std::size_t i = 0; i < rows.size(); ++i) {
            const double x = ax + bx * rows[i][1 + k], y = ay + by * rows[i][0];
            if ((std::abs(pts[i].first - x) > 0.15 || std::abs(pts[i].second - y) > 0.15) && ++off <= 3)
                ADD_FAILURE() << series << " row " << i << ": drawn at " << pts[i].first << "," << pts[i].second
                              << ", sigma.csv puts it at " << x << "," << y;
            EXPECT_LE(pts[i].first, xt.back().first + 0.15);
        }
        EXPECT_EQ(off, 0) << series;
    }
}

// report --verify: the verification figures of a small bdisp verify run (the archive of
// test_cli_verify.cpp): the table's coverage, intervals, mean d2/2 and PIT values are verify.json's
// (rounded as shown), a row per altitude and ellipse kind, and reliability.png and pit.png are
// inlined byte for byte.
TEST(CliReport, VerifyFolderGivesTheCoverageTableAndTheInlinedFigures) {
    const auto dir = temp_dir("cli-report-verify");
    fs::copy_file(bdisp::test::verify_archive() / "cat.sqlite", dir / "cat.sqlite");
    const auto v = run_bdisp("verify --db " + q(dir / "cat.sqlite") + " --site arbatax --lead 12 --balloon '" +
                             std::string(BDISP_SOURCE_DIR) +
                             "/samples/balloon-dtft1.json' --launch-hours 12 --folds 2 --min-pairs 10 "
                             "--altitudes 10000,20000 --out " +
                             q(dir / "verify"));
    ASSERT_EQ(v.exit_code, 0) << v.err;
    const auto traj = write_trajectory(dir);
    const auto d = run_bdisp("disperse --method eq10 --trajectory " + q(traj) + " --models " + q(write_models(dir)) +
                             " --lead-h 18 --altitudes-m 10000,20000 --no-plots --out " + q(dir / "disp"));
    ASSERT_EQ(d.exit_code, 0) << d.err;
    const auto r = run_bdisp("report --disperse " + q(dir / "disp") + " --trajectory " + q(traj) + " --verify " +
                             q(dir / "verify") + " --coastlines none --out " + q(dir / "r.html"));
    ASSERT_EQ(r.exit_code, 0) << r.err;
    EXPECT_NE(r.out.find(", verification"), std::string::npos) << r.out;
    const std::string page = slurp(dir / "r.html");
    EXPECT_NE(page.find("<h2>Verification</h2>"), std::string::npos);
    const auto j = nlohmann::json::parse(slurp(dir / "verify" / "verify.json"));
    const auto rows = table_rows(page, "verification");
    ASSERT_EQ(rows.size(), 3 * j["altitudes"].size());
    std::size_t i = 0;
    for (const auto& a : j["altitudes"])
        for (const char* kind : {"covariance", "paper", "wind_only"}) {
            const auto& row = rows[i++];
            const auto& k = a[kind];
            const std::size_t n_cov = k["coverage"].size();
            ASSERT_EQ(row.size(), 3 + n_cov + 3) << kind;
            EXPECT_DOUBLE_EQ(std::stod(row[0]), a["altitude_m"].get<double>() / 1000);
            EXPECT_EQ(std::stol(row[2]), k["cases"].get<long>());
            for (std::size_t c = 0; c < n_cov; ++c) {
                const auto shown = numbers_in(row[3 + c]);
                const auto& cj = k["coverage"][c];
                ASSERT_EQ(shown.size(), 3u) << row[3 + c];
                EXPECT_NEAR(shown[0], cj["observed"].get<double>(), 5e-4) << kind << " P " << cj["nominal"];
                EXPECT_NEAR(shown[1], cj["interval_95"][0].get<double>(), 5e-4);
                EXPECT_NEAR(shown[2], cj["interval_95"][1].get<double>(), 5e-4);
            }
            const auto mean = numbers_in(row[3 + n_cov]);
            ASSERT_EQ(mean.size(), 3u);
            EXPECT_NEAR(mean[0], k["mean_half_d2"].get<double>(), 5e-4);
            EXPECT_NEAR(mean[1], k["mean_half_d2_interval_95"][0].get<double>(), 5e-4);
            EXPECT_NEAR(mean[2], k["mean_half_d2_interval_95"][1].get<double>(), 5e-4);
            const auto chi2 = numbers_in(row[4 + n_cov]);
            ASSERT_EQ(chi2.size(), 2u);
            EXPECT_NEAR(chi2[0], k["pit_chi2"].get<double>(), 5e-3);
            EXPECT_EQ(chi2[1], k["pit_dof"].get<double>());
            EXPECT_NEAR(std::stod(row[5 + n_cov]), k["pit_p_value"].get<double>(), 5e-4);
        }
    // The header names the nominal probabilities of verify.json.
    for (const auto& c : j["altitudes"][0]["covariance"]["coverage"]) {
        std::ostringstream p;
        p << "coverage at P = " << c["nominal"].get<double>();
        EXPECT_NE(page.find(p.str()), std::string::npos) << p.str();
    }
    for (const char* png : {"reliability.png", "pit.png"})
        EXPECT_NE(page.find("src=\"data:image/png;base64," + base64_of(slurp(dir / "verify" / png)) + "\""),
                  std::string::npos)
            << png << " is not inlined";
    // A folder that is not verify's: one sentence naming the file, exit 1.
    const auto bad = run_bdisp("report --disperse " + q(dir / "disp") + " --trajectory " + q(traj) + " --verify " +
                               q(dir / "disp") + " --coastlines none --force --out " + q(dir / "r.html"));
    EXPECT_EQ(bad.exit_code, 1);
    EXPECT_NE(bad.err.find((dir / "disp" / "verify.json").string()), std::string::npos) << bad.err;
}

// report with a montecarlo folder run with --target: the "Target area" table holds coverage.json's
// target_* values (runs inside, fraction and interval, P(target), its method, the single Gaussian's),
// the area is the file coverage.json names when --target is not given, another --target is said, and
// a target file that cannot be read is one sentence naming --target.
TEST(CliReport, TargetAreaShowsTheMonteCarloPOfTarget) {
    const auto dir = temp_dir("cli-report-target");
    const std::string flight = sample_flight(write_models(dir)) + "--altitudes-m 25000 --no-plots ";
    const auto d = run_bdisp("disperse" + flight + "--out " + q(dir / "disp"));
    ASSERT_EQ(d.exit_code, 0) << d.err;
    // A square around the 25 km position, half-side twice the larger 1-sigma semi-axis.
    const auto row = nlohmann::json::parse(slurp(dir / "disp" / "summary.json"))["rows"][0];
    const double lat = row["lat_deg"], lon = row["lon_deg"];
    const double half_m =
        2.0 * bdisp::test::larger_semi_axis_m(row["sigma_east_m"].get<double>(), row["sigma_north_m"].get<double>(),
                                              row["correlation"].get<double>());
    const auto near = bdisp::test::write_target_square(dir, "near.geojson", lat, lon, half_m / 111132.0,
                                                       half_m / (111320.0 * std::cos(lat * pi / 180)));
    const auto mc = run_bdisp("montecarlo" + flight + "--runs 40 --seed 3 --threads 2 --target " + q(near) + " --out " +
                              q(dir / "mc"));
    ASSERT_EQ(mc.exit_code, 0) << mc.err;
    const auto report = "report --disperse " + q(dir / "disp") + " --montecarlo " + q(dir / "mc") +
                        " --coastlines none --force --out " + q(dir / "r.html");
    const auto r = run_bdisp(report);
    ASSERT_EQ(r.exit_code, 0) << r.err;
    EXPECT_NE(r.out.find(", target area"), std::string::npos) << "the area from coverage.json: " << r.out;
    const std::string page = slurp(dir / "r.html");
    EXPECT_NE(page.find("target area (" + near.string() + ")"), std::string::npos);
    const auto c = nlohmann::json::parse(slurp(dir / "mc" / "coverage.json"))["rows"][0];
    const auto rows = table_rows(page, "target");
    ASSERT_EQ(rows.size(), 1u);
    ASSERT_EQ(rows[0].size(), 6u);
    EXPECT_DOUBLE_EQ(std::stod(rows[0][0]), 25.0);
    EXPECT_EQ(numbers_in(rows[0][1]),
              (std::vector<double>{c["target_n_inside"].get<double>(), c["n_runs"].get<double>()}));
    const auto frac = numbers_in(rows[0][2]);
    ASSERT_EQ(frac.size(), 3u);
    EXPECT_NEAR(frac[0], c["target_inside_frac"].get<double>(), 5e-5);
    EXPECT_NEAR(frac[1], c["target_inside_interval_95"][0].get<double>(), 5e-5);
    EXPECT_NEAR(frac[2], c["target_inside_interval_95"][1].get<double>(), 5e-5);
    EXPECT_NEAR(std::stod(rows[0][3]), c["target_probability"].get<double>(), 5e-5);
    EXPECT_EQ(rows[0][4], c["target_probability_method"].get<std::string>());
    EXPECT_NEAR(std::stod(rows[0][5]), c["target_probability_gaussian"].get<double>(), 5e-5);
    // Another area than coverage.json's: drawn, and said.
    const auto far = bdisp::test::write_target_square(dir, "far.geojson", lat + 0.5, lon, 0.05, 0.05);
    const auto other = run_bdisp(report + " --target " + q(far));
    ASSERT_EQ(other.exit_code, 0) << other.err;
    EXPECT_NE(other.err.find("is that of " + near.string()), std::string::npos) << other.err;
    const auto bad = run_bdisp(report + " --target " + q(dir / "missing.geojson"));
    EXPECT_EQ(bad.exit_code, 1);
    EXPECT_NE(bad.err.find("--target"), std::string::npos) << bad.err;
    EXPECT_NE(bad.err.find("missing.geojson"), std::string::npos) << bad.err;
}

// montecarlo.png is a map: launched 100 km west of Arbatax, inland, the balloon's 25 km position lies
// on Sardinia's east coast, which between 39.85 and 40.03 N runs north-south between 9.62 and 9.76 E
// (Tortoli, Arbatax, Bari Sardo). The panel's scale comes from the covariance ellipse drawn in it:
// its east-west extent is 2 k sigma_E (k = sqrt(-2 ln(1 - P))) with coverage.json's analytic sigma_E,
// its centre the nominal position. Every coast-coloured pixel of the panel must then fall within
// that band of longitude, in rows spanning most of the ellipse's height. The title (its gnuplot
// script, kept with $BDISP_GNUPLOT_SCRIPTS) names the launch time and the lead.
TEST(CliReport, MonteCarloPngIsAMapWithTheCoastWhereItIs) {
    const auto dir = temp_dir("cli-mc-png");
    fs::create_directories(dir / "scripts");
    const auto mc =
        run_bdisp("montecarlo" + sample_flight(write_models(dir)) +
                      "--launch-lon-deg 8.5 --runs 30 --seed 3 --threads 2 --altitudes-m 25000 --out " + q(dir / "mc"),
                  "BDISP_GNUPLOT_SCRIPTS=" + q(dir / "scripts") + " ");
    ASSERT_EQ(mc.exit_code, 0) << mc.err;
    const std::string script = slurp(dir / "scripts" / "montecarlo.png.gp");
    EXPECT_NE(script.find("title \"launch 2007-02-24T10:00:00Z, lead 18 h: Monte Carlo check of the analytic "
                          "dispersion (30 runs, P = 0.997)\""),
              std::string::npos)
        << script.substr(0, 400);
    EXPECT_NE(script.find("set xlabel \"east of the predicted position (km)\""), std::string::npos);
    EXPECT_NE(script.find("set ylabel \"north (km)\""), std::string::npos);

    const auto row = nlohmann::json::parse(slurp(dir / "mc" / "coverage.json"))["rows"][0];
    const double lat0 = row["nominal_lat_deg"], lon0 = row["nominal_lon_deg"];
    const double k = std::sqrt(-2.0 * std::log(1.0 - 0.997));
    const double half_e_km = k * row["analytic_sigma_east_m"].get<double>() / 1000.0,
                 half_n_km = k * row["analytic_sigma_north_m"].get<double>() / 1000.0;
    const Image im = read_png(dir / "mc" / "montecarlo.png");
    ASSERT_GT(im.width, 0);
    const Rgb red{0xd6, 0x27, 0x28}, coast{0xa6, 0x76, 0x1d};
    int x0 = im.width, x1 = -1, y_at_x0 = 0;
    for (int y = 0; y < im.height; ++y)
        for (int x = 0; x < im.width; ++x)
            if (near_colour(im.at(x, y), red, 12)) {
                if (x < x0) x0 = x, y_at_x0 = y;
                x1 = std::max(x1, x);
            }
    ASSERT_GT(x1 - x0, 100) << "no covariance ellipse";
    const double px_per_km = (x1 - x0) / (2.0 * half_e_km), cx = 0.5 * (x0 + x1);
    const double half_h_px = px_per_km * half_n_km;
    const double m_per_deg_lon = pi / 180 * 6378137.0 * std::cos(lat0 * pi / 180);
    auto x_of_lon = [&](double lon) { return cx + (lon - lon0) * m_per_deg_lon / 1000.0 * px_per_km; };
    const double west = x_of_lon(9.62), east = x_of_lon(9.76);
    int n = 0, outside = 0, y_min = im.height, y_max = -1;
    for (int y = std::max(0, static_cast<int>(y_at_x0 - 1.5 * half_h_px));
         y < std::min(im.height, static_cast<int>(y_at_x0 + 1.5 * half_h_px)); ++y)
        for (int x = 0; x < im.width; ++x) {
            if (!near_colour(im.at(x, y), coast, 10)) continue;
            ++n, y_min = std::min(y_min, y), y_max = std::max(y_max, y);
            if ((x < west - 2 || x > east + 2) && ++outside <= 3)
                ADD_FAILURE() << "coast-coloured pixel at " << x << "," << y << ", outside 9.62-9.76 E (x " << west
                              << " to " << east << ")";
        }
    std::cerr << "ellipse x " << x0 << ".." << x1 << " (" << px_per_km << " px/km); coast band x " << west << ".."
              << east << "; " << n << " coast pixels in rows " << y_min << ".." << y_max << "\n";
    EXPECT_GT(n, 100) << "the coast of Sardinia is in the panel";
    EXPECT_EQ(outside, 0);
    EXPECT_GT(y_max - y_min, 1.5 * half_h_px) << "the coast runs north-south through the panel";
}

// dispersion.png and sigma.png name the launch time and the lead in their titles (their gnuplot
// scripts, kept with $BDISP_GNUPLOT_SCRIPTS), the map's axes their unit, and each altitude's label
// stands beside its ellipse: at or east of the covariance ellipse's east-most point, x_c + k
// sqrt(sigma_E^2) (k for P), within the ellipse's north-south extent.
TEST(CliReport, DispersionAndSigmaPngTitlesNameTheLaunchAndTheLead) {
    const auto dir = temp_dir("cli-png-titles");
    fs::create_directories(dir / "scripts");
    const auto d =
        run_bdisp("disperse" + sample_flight(write_models(dir)) + "--altitudes-m 10000,25000 --out " + q(dir / "disp"),
                  "BDISP_GNUPLOT_SCRIPTS=" + q(dir / "scripts") + " ");
    ASSERT_EQ(d.exit_code, 0) << d.err;
    const std::string map = slurp(dir / "scripts" / "dispersion.png.gp");
    EXPECT_NE(map.find("set title \"launch 2007-02-24T10:00:00Z, lead 18 h: dispersion (P = 0.997)\""),
              std::string::npos)
        << map.substr(0, 400);
    EXPECT_NE(map.find("set xlabel \"east of launch (km)\""), std::string::npos);
    EXPECT_NE(map.find("set ylabel \"north of launch (km)\""), std::string::npos);
    const std::string sigma = slurp(dir / "scripts" / "sigma.png.gp");
    EXPECT_NE(sigma.find("title \"launch 2007-02-24T10:00:00Z, lead 18 h: position error of the ascent"),
              std::string::npos)
        << sigma.substr(0, 400);
    EXPECT_NE(sigma.find("set xlabel \"standard deviation (km)\""), std::string::npos);
    // The labels: east of launch from the summary's positions (spherical, 0.5% is ample here).
    const auto summary = nlohmann::json::parse(slurp(dir / "disp" / "summary.json"));
    const double k = std::sqrt(-2.0 * std::log(1.0 - 0.997));
    for (const auto& row : summary["rows"]) {
        const double alt_km = row["altitude_m"].get<double>() / 1000.0;
        std::ostringstream label;
        label << "set label '" << alt_km << " km' at ";
        const auto at = map.find(label.str());
        ASSERT_NE(at, std::string::npos) << label.str();
        const double x = std::stod(map.substr(at + label.str().size()));
        const double y = std::stod(map.substr(map.find(',', at + label.str().size()) + 1));
        const double lat = row["lat_deg"], lon = row["lon_deg"];
        const double m_per_deg = pi / 180 * 6371008.8;
        const double ce = (lon - 9.70) * m_per_deg * std::cos(39.93 * pi / 180) / 1000,
                     cn = (lat - 39.93) * m_per_deg / 1000;
        const double se = row["sigma_east_m"].get<double>() / 1000, sn = row["sigma_north_m"].get<double>() / 1000;
        EXPECT_GE(x, ce + k * se - 0.005 * (std::abs(ce) + k * se) - 0.01)
            << alt_km << " km: the label is west of its ellipse's east end";
        EXPECT_LE(x, ce + 2 * k * se) << alt_km << " km: the label is far east of its ellipse";
        EXPECT_LE(std::abs(y - cn), k * sn * 1.5 + std::abs(ce) * 0.005) << alt_km << " km";
    }
}
