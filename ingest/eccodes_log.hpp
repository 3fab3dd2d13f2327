#pragma once
// ecCodes' own messages ("ECCODES ERROR   :  ...") as detail of bdisp's error for the file being
// read, instead of raw lines on stderr (hostile input, docs/hostile.md). The one place bdisp installs ecCodes'
// logging procedure; check() in ingest/codes.hpp appends what was collected.

#include <string>

namespace bdisp::ingest {

/// Installs bdisp's logging procedure on ecCodes' default context (once per process; later calls
/// do nothing). From then on ecCodes' messages are kept per thread, the last few of each, until
/// taken or cleared.
void install_eccodes_log();

/// Forgets what ecCodes said so far on this thread (call when a new file starts).
void clear_eccodes_log();

/// What ecCodes said on this thread since the last clear, "; "-separated with its level
/// ("ECCODES ERROR: ..."), and forgets it. Empty when nothing was said.
std::string take_eccodes_log();

/// bdisp's words for what an ecCodes return code means about a message ("the message lacks a key
/// it needs", ...); empty for codes without a better sentence than ecCodes' own.
std::string describe_codes_error(int rc);

}  // namespace bdisp::ingest
