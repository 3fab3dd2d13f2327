#pragma once
// A folder that the test processes of one build make once and then only read: an archive and its
// ingested catalog that several CLI tests start from. ctest runs every test in its own process,
// so GoogleTest's SetUpTestSuite alone would make it once per test.

#include <fcntl.h>
#include <sys/file.h>
#include <sys/stat.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <functional>
#include <sstream>
#include <stdexcept>
#include <string>
#include <system_error>

namespace bdisp::test {

/// BUILD/test-cache/NAME (BUILD: the folder above the bdisp binary's bin/), made by `make(dir)` when
/// it is missing or was made by other commands (`key`: the command lines that make it) or another
/// bdisp binary (its size and modification time). Processes that ask at the same time wait on a
/// lock and find it made. `make` returns false when it failed; the folder is then removed and the
/// next caller tries again. Callers must not change what is inside: copy what they write to.
inline std::filesystem::path shared_folder(const std::string& name, const std::string& key,
                                           const std::function<bool(const std::filesystem::path&)>& make) {
    namespace fs = std::filesystem;
    const fs::path binary = BDISP_BINARY;
    const fs::path root = binary.parent_path().parent_path() / "test-cache";
    fs::create_directories(root);
    const fs::path dir = root / name, stamp_file = root / (name + ".stamp");
    struct stat st {};
    if (::stat(binary.c_str(), &st) != 0) throw std::runtime_error("cannot stat " + binary.string());
    std::ostringstream stamp;
    stamp << key << "\n" << st.st_size << " " << st.st_mtim.tv_sec << "." << st.st_mtim.tv_nsec << "\n";

    const int lock = ::open((root / (name + ".lock")).c_str(), O_CREAT | O_RDWR | O_CLOEXEC, 0644);
    if (lock < 0 || ::flock(lock, LOCK_EX) != 0) throw std::runtime_error("cannot lock " + (root / name).string());
    struct Unlock {
        int fd;
        ~Unlock() { ::close(fd); }  // closing releases the flock
    } unlock{lock};
    std::ifstream in(stamp_file);
    std::stringstream have;
    have << in.rdbuf();
    if (fs::is_directory(dir) && have.str() == stamp.str()) return dir;
    std::error_code ec;
    fs::remove(stamp_file, ec);
    fs::remove_all(dir, ec);
    fs::create_directories(dir);
    if (!make(dir)) {
        fs::remove_all(dir, ec);
        throw std::runtime_error("making the shared test folder " + dir.string() + " failed");
    }
    std::ofstream(stamp_file) << stamp.str();
    return dir;
}

}  // namespace bdisp::test
