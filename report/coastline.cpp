#include "report/coastline.hpp"

#include "core/error.hpp"

#include <fmt/core.h>
#include <netcdf.h>

#include <dlfcn.h>

#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <string>

namespace bdisp::report {

namespace {

namespace fs = std::filesystem;

// libnetcdf is loaded when coastlines are first read, not linked: with what it pulls in (HDF5, curl,
// GnuTLS, Kerberos, LDAP, ICU: 38 of the 60 libraries bdisp loaded) it cost every bdisp process
// about 20 ms of CPU in the dynamic loader (measured with an empty program linked both ways), the
// decode workers of ingest and of the --forecast commands included, while only the report and the
// plots' maps read coastlines. The functions used, typed by netcdf.h's own declarations.
struct NetCdf {
    decltype(&nc_open) open = nullptr;
    decltype(&nc_close) close = nullptr;
    decltype(&nc_inq_varid) inq_varid = nullptr;
    decltype(&nc_get_var1_int) get_var1_int = nullptr;
    decltype(&nc_get_vara_short) get_vara_short = nullptr;
    decltype(&nc_get_vara_int) get_vara_int = nullptr;
    decltype(&nc_strerror) strerror = nullptr;
};

template <class F>
void bind(void* lib, F& f, const char* name) {
    void* p = ::dlsym(lib, name);
    if (p == nullptr) throw DataError(fmt::format("coastlines: {} has no function {}", BDISP_NETCDF_SONAME, name));
    f = reinterpret_cast<F>(p);  // POSIX: a dlsym result converts to the function pointer it names
}

const NetCdf& netcdf() {
    // A throw leaves the static uninitialised: the next call tries again.
    static const NetCdf nc = [] {
        void* lib = ::dlopen(BDISP_NETCDF_SONAME, RTLD_NOW | RTLD_LOCAL);  // never closed: the process keeps it
        if (lib == nullptr)
            throw DataError(fmt::format("coastlines: cannot load {} (Debian package libnetcdf19): {}",
                                        BDISP_NETCDF_SONAME, ::dlerror()));
        NetCdf f;
        bind(lib, f.open, "nc_open");
        bind(lib, f.close, "nc_close");
        bind(lib, f.inq_varid, "nc_inq_varid");
        bind(lib, f.get_var1_int, "nc_get_var1_int");
        bind(lib, f.get_vara_short, "nc_get_vara_short");
        bind(lib, f.get_vara_int, "nc_get_vara_int");
        bind(lib, f.strerror, "nc_strerror");
        return f;
    }();
    return nc;
}

// The file layout is GMT's (gmt_shore.c): bins of B minutes numbered row by row from the north
// pole westward-origin 0 E; each bin lists segments, each segment points stored as unsigned 16-bit
// offsets from the bin's south-west corner in units of B/60/65535 degrees. A segment's info packs
// n_points << 9 | level << 6 | entry << 3 | exit.
class NcFile {
public:
    explicit NcFile(const fs::path& path) : m_path(path.string()) {
        if (!fs::exists(path))
            throw DataError(fmt::format(
                "coastlines: {} is missing (Debian package gmt-gshhg-low, or set BDISP_GSHHG_DIR)", m_path));
        check(netcdf().open(m_path.c_str(), NC_NOWRITE, &m_id), "open", "");
    }
    NcFile(const NcFile&) = delete;
    NcFile& operator=(const NcFile&) = delete;
    ~NcFile() { netcdf().close(m_id); }

    int var(const char* name) const {
        int v = -1;
        check(netcdf().inq_varid(m_id, name, &v), "find variable", name);
        return v;
    }
    int scalar_int(const char* name) const {
        int value = 0;
        const std::size_t start = 0;
        check(netcdf().get_var1_int(m_id, var(name), &start, &value), "read", name);
        return value;
    }
    template <class T>
    std::vector<T> ints(const char* name, std::size_t start, std::size_t count) const {
        std::vector<T> out(count);
        if (count == 0) return out;
        int rc = 0;
        if constexpr (sizeof(T) == 2)
            rc = netcdf().get_vara_short(m_id, var(name), &start, &count, reinterpret_cast<short*>(out.data()));
        else
            rc = netcdf().get_vara_int(m_id, var(name), &start, &count, out.data());
        check(rc, "read", name);
        return out;
    }

private:
    void check(int rc, const char* what, const char* name) const {
        if (rc != NC_NOERR)
            throw DataError(
                fmt::format("coastlines: cannot {} {} in {}: {}", what, name, m_path, netcdf().strerror(rc)));
    }
    std::string m_path;
    int m_id = -1;
};

}  // namespace

fs::path gshhg_dir() {
    if (const char* env = std::getenv("BDISP_GSHHG_DIR")) return env;
    return BDISP_GSHHG_DIR;
}

char coastline_resolution_for(const LonLatBox& box) {
    const double width_deg = box.east_deg - box.west_deg;
    return width_deg < 8.0 ? 'i' : width_deg < 60.0 ? 'l' : 'c';
}

std::vector<Polyline> coastlines(const LonLatBox& box, char resolution) {
    if (!(resolution == 'c' || resolution == 'l' || resolution == 'i' || resolution == 'h' || resolution == 'f'))
        throw DataError(fmt::format("coastlines: no GSHHG resolution '{}' (c, l, i, h or f)", resolution));
    const NcFile nc(gshhg_dir() / fmt::format("binned_GSHHS_{}.nc", resolution));
    const int bin_minutes = nc.scalar_int("Bin_size_in_minutes");
    const int nx = nc.scalar_int("N_bins_in_360_longitude_range");
    const int ny = nc.scalar_int("N_bins_in_180_degree_latitude_range");
    const int n_bins = nc.scalar_int("N_bins_in_file");
    if (bin_minutes <= 0 || nx * ny != n_bins) throw DataError("coastlines: not a GSHHG binned file (bin counts)");
    const double bin_deg = bin_minutes / 60.0, unit_deg = bin_deg / 65535.0;

    const auto first_seg = nc.ints<int>("Id_of_first_segment_in_a_bin", 0, static_cast<std::size_t>(n_bins));
    const auto n_seg = nc.ints<std::int16_t>("N_segments_in_a_bin", 0, static_cast<std::size_t>(n_bins));
    std::vector<Polyline> out;
    const int row0 = std::max(0, static_cast<int>(std::floor((90.0 - box.north_deg) / bin_deg)));
    const int row1 = std::min(ny - 1, static_cast<int>(std::floor((90.0 - box.south_deg) / bin_deg)));
    for (int row = row0; row <= row1; ++row)
        for (int col = 0; col < nx; ++col) {
            const int bin = row * nx + col;
            if (n_seg[bin] <= 0) continue;
            // The bin's west edge, shifted by whole turns into [west - bin, west + 360 - bin).
            double lon_sw = col * bin_deg;
            lon_sw -= 360.0 * std::floor((lon_sw - (box.west_deg - bin_deg)) / 360.0);
            if (lon_sw > box.east_deg) continue;
            const double lat_sw = 90.0 - (row + 1) * bin_deg;
            const auto count = static_cast<std::size_t>(n_seg[bin]);
            const auto start = static_cast<std::size_t>(first_seg[bin]);
            const auto info = nc.ints<int>("Embedded_npts_levels_exit_entry_for_a_segment", start, count);
            const auto first_point = nc.ints<int>("Id_of_first_point_in_a_segment", start, count);
            for (std::size_t s = 0; s < count; ++s) {
                const int level = (info[s] >> 6) & 7;
                if (level != 1 && level != 2) continue;  // 1 land/ocean, 2 lakes; 3-4 islands in lakes, 5-6 Antarctica
                const auto n = static_cast<std::size_t>(info[s] >> 9);
                const auto dx = nc.ints<std::uint16_t>("Relative_longitude_from_SW_corner_of_bin",
                                                       static_cast<std::size_t>(first_point[s]), n);
                const auto dy = nc.ints<std::uint16_t>("Relative_latitude_from_SW_corner_of_bin",
                                                       static_cast<std::size_t>(first_point[s]), n);
                Polyline line;
                line.reserve(n + 1);
                for (std::size_t i = 0; i < n; ++i)
                    line.emplace_back(lon_sw + dx[i] * unit_deg, lat_sw + dy[i] * unit_deg);
                // entry == exit == 4: a whole polygon inside the bin, closed here.
                if (((info[s] >> 3) & 7) == 4 && !line.empty()) line.push_back(line.front());
                if (line.size() >= 2) out.push_back(std::move(line));
            }
        }
    return out;
}

}  // namespace bdisp::report
