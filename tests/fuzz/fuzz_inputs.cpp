// libFuzzer target: bdisp's readers of user text, the balloon JSON (model::parse_balloon) and the
// trajectory CSV (model::read_trajectory_csv), on arbitrary bytes. Expected failures are
// bdisp::Error; anything else, a crash or a sanitizer report is a finding.

#include "core/error.hpp"
#include "model/balloon.hpp"
#include "model/trajectory_csv.hpp"

#include <unistd.h>

#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <string_view>

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    const std::string_view text(reinterpret_cast<const char*>(data), size);
    try {
        (void)bdisp::model::parse_balloon(text, "fuzz.json");
    } catch (const bdisp::Error&) {
    }
    static const std::string path = std::string(std::getenv("TMPDIR") ? std::getenv("TMPDIR") : "/tmp") +
                                    "/bdisp_fuzz_csv_" + std::to_string(::getpid()) + ".csv";
    std::FILE* f = std::fopen(path.c_str(), "wb");
    if (f == nullptr) return 0;
    std::fwrite(data, 1, size, f);
    std::fclose(f);
    try {
        (void)bdisp::model::read_trajectory_csv(path);
    } catch (const bdisp::Error&) {
    }
    return 0;
}
