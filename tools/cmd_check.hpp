#pragma once

#include "tools/command.hpp"

namespace bdisp::tools {

/// `bdisp check`: the full integrity check of a catalog file (exit 0 sound, 1 damaged).
std::unique_ptr<Command> make_check_command();

}  // namespace bdisp::tools
