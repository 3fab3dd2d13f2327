#include "ingest/eccodes_log.hpp"

#include <eccodes.h>

#include <deque>
#include <mutex>

namespace bdisp::ingest {
namespace {

// The last messages of each thread: a corrupt file makes ecCodes repeat itself (114 identical
// lines in the hostile run), and only the newest say why the read failed.
constexpr std::size_t max_kept = 4;

std::deque<std::string>& thread_log() {
    thread_local std::deque<std::string> log;
    return log;
}

const char* level_name(int level) {
    switch (level) {
        case CODES_LOG_ERROR:
            return "ECCODES ERROR";
        case CODES_LOG_FATAL:
            return "ECCODES FATAL";
        case CODES_LOG_WARNING:
            return "ECCODES WARNING";
        case CODES_LOG_INFO:
            return "ECCODES INFO";
        default:
            return "ECCODES DEBUG";
    }
}

void keep(const codes_context* /*c*/, int level, const char* message) {
    auto& log = thread_log();
    std::string line = std::string(level_name(level)) + ": " + (message != nullptr ? message : "");
    while (!line.empty() && (line.back() == '\n' || line.back() == ' ')) line.pop_back();
    if (!log.empty() && log.back() == line) return;  // the same line again says nothing new
    log.push_back(std::move(line));
    if (log.size() > max_kept) log.pop_front();
}

}  // namespace

void install_eccodes_log() {
    static std::once_flag once;
    std::call_once(once, [] { codes_context_set_logging_proc(codes_context_get_default(), keep); });
}

void clear_eccodes_log() { thread_log().clear(); }

std::string take_eccodes_log() {
    auto& log = thread_log();
    std::string out;
    for (const auto& line : log) out += (out.empty() ? "" : "; ") + line;
    log.clear();
    return out;
}

std::string describe_codes_error(int rc) {
    switch (rc) {
        case CODES_NOT_FOUND:
            return "the message lacks a key it needs (corrupt, or a product bdisp does not read)";
        case CODES_OUT_OF_MEMORY:
            return "the message declares a length or a number of values no real field has (corrupt message)";
        case CODES_PREMATURE_END_OF_FILE:
        case CODES_END_OF_FILE:
            return "the file ends inside the message (truncated)";
        case CODES_7777_NOT_FOUND:
            return "the message has no end marker 7777 where its length says (truncated or corrupt)";
        case CODES_WRONG_LENGTH:
        case CODES_INVALID_MESSAGE:
        case CODES_INVALID_GRIB:
        case CODES_INVALID_SECTION_NUMBER:
            return "the message's sections do not fit together (corrupt message)";
        case CODES_DECODING_ERROR:
        case CODES_WRONG_ARRAY_SIZE:
        case CODES_ARRAY_TOO_SMALL:
        case CODES_WRONG_BITMAP_SIZE:
        case CODES_NO_VALUES:
            return "the values of the message cannot be decoded (corrupt data or bitmap section)";
        case CODES_WRONG_GRID:
        case CODES_GEOCALCULUS_PROBLEM:
        case CODES_OUT_OF_AREA:
            return "the grid the message describes is inconsistent";
        case CODES_FUNCTIONALITY_NOT_ENABLED:
            return "the message uses a packing this ecCodes build cannot decode";
        default:
            return {};
    }
}

}  // namespace bdisp::ingest
