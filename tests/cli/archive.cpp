#include "tests/cli/archive.hpp"

#include "core/constants.hpp"
#include "tests/ingest/fixtures.hpp"

#include <cmath>

namespace bdisp::test {

double archive_value(const ArchiveField& f, double lat, double lon, double offset) {
    const double p = static_cast<double>(f.level_hpa);
    const double days = static_cast<double>(f.base_time % (400 * 86400)) / 86400.0;
    if (f.param == "t") return 210.0 + 0.08 * p + 0.1 * lat - 0.05 * lon + 0.01 * f.step_h + 0.1 * days + offset;
    if (f.param == "u") return 2.0 + 0.03 * p + 0.2 * lat + 0.01 * f.step_h - 0.05 * days;
    if (f.param == "v") return -4.0 + 0.01 * p + 0.1 * lon + 0.02 * days;
    // Geopotential, m2/s2: about 7 km of scale height, tilted with latitude.
    return constants::g0_m_s2 * (7000.0 * std::log(1000.0 / p) + 2.0 * lat + 3.0 * days);
}

std::vector<ArchiveField> profile_fields(const std::string& kind, UtcSeconds base, long step_h,
                                         const std::vector<std::string>& params) {
    std::vector<ArchiveField> out;
    for (const auto& param : params)
        for (long level : archive_levels_hpa) out.push_back({kind, base, step_h, param, level});
    return out;
}

void write_archive_file(const std::filesystem::path& path, const std::vector<ArchiveField>& fields, double offset) {
    std::filesystem::remove(path);
    for (const auto& f : fields) {
        auto h = make_message("regular_ll_pl_grib2", {{"shortName", f.param},
                                                      {"typeOfLevel", std::string("isobaricInhPa")},
                                                      {"level", f.level_hpa},
                                                      {"dataType", f.kind},
                                                      {"dataDate", grib_date(f.base_time)},
                                                      {"dataTime", grib_time(f.base_time)},
                                                      {"stepUnits", 1L},
                                                      {"step", f.step_h},
                                                      {"bitsPerValue", 16L}});
        fill_values(h.get(), [&](double lat, double lon) { return archive_value(f, lat, lon, offset); });
        append_message(path, h.get());
    }
}

std::vector<std::filesystem::path> write_day_archive(const std::filesystem::path& dir, int days, UtcSeconds t0) {
    std::vector<std::filesystem::path> files;
    for (int d = 0; d < days; ++d) {
        const UtcSeconds base = t0 + d * 86400;
        const std::filesystem::path day = dir / ("day" + std::to_string(d));
        std::filesystem::create_directories(day);
        struct Spec {
            std::string kind;
            UtcSeconds base;
            long step;
            std::string name;
        };
        for (const Spec& s : {Spec{"an", base, 0, "an00.grib2"}, Spec{"an", base + 43200, 0, "an12.grib2"},
                              Spec{"fc", base, 6, "fc06.grib"}, Spec{"fc", base, 12, "fc12.grb"}}) {
            files.push_back(day / s.name);
            write_archive_file(files.back(), profile_fields(s.kind, s.base, s.step));
        }
    }
    return files;
}

}  // namespace bdisp::test
