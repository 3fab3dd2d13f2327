// libFuzzer target: the GRIB path of bdisp on arbitrary bytes. The bytes are checked and split
// (check_and_split_message, bdisp's own code, no ecCodes), then the whole file goes through
// SiteDecoder::decode_file: bdisp's reading, classification (classify_message) and site
// decoding (site weights, values). Expected failures are bdisp::Error; anything else, a crash or
// a sanitizer report is a finding. tests/fuzz/README in docs/robustness.md.

#include "core/error.hpp"
#include "ingest/grib_decoder.hpp"
#include "ingest/grib_scan.hpp"

#include <unistd.h>

#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

namespace {

std::string input_path() {
    // One file per fuzzing process, rewritten for each input.
    const char* dir = std::getenv("TMPDIR");
    return std::string(dir ? dir : "/tmp") + "/bdisp_fuzz_grib_" + std::to_string(::getpid()) + ".grib";
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    try {
        (void)bdisp::ingest::check_and_split_message(std::vector<unsigned char>(data, data + size));
    } catch (const bdisp::Error&) {
    }
    static const std::string path = input_path();
    std::FILE* f = std::fopen(path.c_str(), "wb");
    if (f == nullptr) return 0;
    std::fwrite(data, 1, size, f);
    std::fclose(f);
    static const bdisp::ingest::SiteDecoder bilinear(40.0, 9.5);
    static const bdisp::ingest::SiteDecoder nearest(40.0, 9.5, {bdisp::ingest::InterpMethod::nearest, true});
    for (const auto* d : {&bilinear, &nearest}) {
        try {
            (void)d->decode_file(path);
        } catch (const bdisp::Error&) {
        }
    }
    return 0;
}
