#pragma once
#include "tools/command.hpp"

namespace bdisp::tools {
std::unique_ptr<Command> make_verify_command();
}
