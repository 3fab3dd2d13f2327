// libFuzzer target: the GRIB path of bdisp on arbitrary bytes. The bytes are checked and split
// (check_and_split_message, bdisp's own code, no ecCodes), then the whole input goes through
// SiteDecoder::decode_bytes (decode_file's reading from memory): bdisp's reading, classification
// (classify_message) and site decoding (site weights, values). Expected failures are bdisp::Error;
// anything else, a crash or a sanitizer report is a finding. docs/robustness.md.
// Each input is decoded once, from memory, by one of two decoders (bilinear, or nearest with step-0
// forecasts as analyses) chosen by the parity of its size, so both paths are fuzzed at the cost of
// one decode and no file per input.

#include "core/error.hpp"
#include "ingest/grib_decoder.hpp"
#include "ingest/grib_scan.hpp"

#include <cstdint>
#include <vector>

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    try {
        (void)bdisp::ingest::check_and_split_message(std::vector<unsigned char>(data, data + size));
    } catch (const bdisp::Error&) {
    }
    static const bdisp::ingest::SiteDecoder bilinear(40.0, 9.5);
    static const bdisp::ingest::SiteDecoder nearest(40.0, 9.5, {bdisp::ingest::InterpMethod::nearest, true});
    const bdisp::ingest::SiteDecoder& decoder = size % 2 == 0 ? bilinear : nearest;
    try {
        (void)decoder.decode_bytes(data, size, "fuzz input");
    } catch (const bdisp::Error&) {
    }
    return 0;
}
