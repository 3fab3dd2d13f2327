#pragma once
// RAII around the ecCodes C API and the single place its return codes are checked.
// Only ingest/ includes eccodes.h (DESIGN.md).

#include "core/error.hpp"
#include "ingest/eccodes_log.hpp"

#include <eccodes.h>

#include <memory>
#include <string>

namespace bdisp::ingest {

struct CodesHandleDelete {
    void operator()(codes_handle* h) const noexcept { codes_handle_delete(h); }
};
using CodesHandle = std::unique_ptr<codes_handle, CodesHandleDelete>;

struct CodesIteratorDelete {
    void operator()(codes_iterator* it) const noexcept { codes_grib_iterator_delete(it); }
};
using CodesIterator = std::unique_ptr<codes_iterator, CodesIteratorDelete>;

/// Throws GribError when rc is not CODES_SUCCESS: what was being done, the file, the 1-based
/// message number (0: not known) and the key, then what is wrong in bdisp's words
/// (describe_codes_error) with ecCodes' own message and the lines its log printed on this thread
/// (ingest/eccodes_log.hpp) as detail.
inline void check(int rc, const std::string& what, const std::string& file = {}, long message_index = 0,
                  const std::string& key = {}) {
    if (rc == CODES_SUCCESS) return;
    std::string msg = what;
    if (!key.empty()) msg += " (key '" + key + "')";
    if (!file.empty()) {
        msg += " in " + file;
        if (message_index > 0) msg += ", message " + std::to_string(message_index);
    }
    msg += ": ";
    const std::string reason = describe_codes_error(rc);
    const std::string log = take_eccodes_log();
    std::string detail = std::string("ecCodes: ") + codes_get_error_message(rc);
    if (!log.empty()) detail += "; " + log;
    msg += reason.empty() ? detail : reason + " (" + detail + ")";
    throw GribError(msg, rc, file, message_index, key);
}

}  // namespace bdisp::ingest
