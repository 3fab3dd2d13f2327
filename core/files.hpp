#pragma once
// Filesystem steps every command shares, with their failures as one DataError sentence naming the
// path (std::filesystem's exceptions reached main as "internal error").

#include "core/error.hpp"

#include <fmt/core.h>

#include <algorithm>
#include <filesystem>
#include <string>
#include <system_error>
#include <vector>

namespace bdisp {

/// Throws DataError naming the path when `dir` exists and is not a folder, or one of its parents
/// is a file: what create_output_folder would refuse, checked before any work is done.
inline void check_output_folder(const std::filesystem::path& dir) {
    namespace fs = std::filesystem;
    std::error_code ec;
    if (fs::is_directory(dir, ec)) return;
    if (fs::exists(fs::symlink_status(dir, ec)))
        throw DataError(fmt::format("the output folder {} exists and is not a folder", dir.string()));
    for (fs::path p = dir.parent_path(); !p.empty(); p = p.parent_path()) {
        const fs::file_status st = fs::status(p, ec);
        if (fs::exists(st) && !fs::is_directory(st))
            throw DataError(fmt::format("cannot create the output folder {}: {} is a file, not a folder", dir.string(),
                                        p.string()));
        if (fs::exists(st) || p == p.parent_path()) break;
    }
}

/// Makes the output folder `dir` and its parents (nothing when it is a folder already). Throws
/// DataError naming the path when `dir` or one of its parents is a file, or when the folder
/// cannot be created (read-only file system, permissions).
inline void create_output_folder(const std::filesystem::path& dir) {
    namespace fs = std::filesystem;
    check_output_folder(dir);
    std::error_code ec;
    if (fs::is_directory(dir, ec)) return;
    fs::create_directories(dir, ec);
    if (ec) throw DataError(fmt::format("cannot create the output folder {}: {}", dir.string(), ec.message()));
}

/// The regular files under the folder `dir`, walked recursively (symbolic links to folders are
/// not followed), sorted by path. Throws DataError naming the first folder that cannot be read.
inline std::vector<std::filesystem::path> regular_files_under(const std::filesystem::path& dir) {
    namespace fs = std::filesystem;
    std::vector<fs::path> out;
    std::error_code ec;
    fs::recursive_directory_iterator it(dir, ec);
    if (ec) throw DataError(fmt::format("cannot read the folder {}: {}", dir.string(), ec.message()));
    for (const fs::recursive_directory_iterator end; it != end;) {
        const fs::path current = it->path();
        if (it->is_regular_file(ec)) out.push_back(current);
        it.increment(ec);
        if (ec)
            throw DataError(fmt::format("cannot read the folder {}: {}",
                                        fs::is_directory(current) ? current.string() : dir.string(), ec.message()));
    }
    std::sort(out.begin(), out.end());
    return out;
}

}  // namespace bdisp
