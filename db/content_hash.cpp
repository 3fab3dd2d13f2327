#include "db/content_hash.hpp"

#include "core/error.hpp"

#include <fmt/core.h>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <memory>
#include <vector>

namespace bdisp::db {

std::string file_content_hash(const std::filesystem::path& path) {
    struct FileClose {
        void operator()(std::FILE* f) const noexcept { std::fclose(f); }
    };
    std::unique_ptr<std::FILE, FileClose> f(std::fopen(path.c_str(), "rb"));
    if (!f) throw DataError("cannot read " + path.string() + ": " + std::strerror(errno));
    // One buffer per thread, made once and not zero-filled (every byte hashed is one fread wrote): a
    // fresh 1 MiB buffer per file cost its zeroing and page faults, as much as hashing a small file.
    // 256 KiB stays in the core's cache between the kernel's copy and the hash.
    constexpr std::size_t buf_size = 256 * 1024;
    thread_local const auto buf = std::make_unique_for_overwrite<std::byte[]>(buf_size);
    Xxh64 h;
    for (;;) {
        const std::size_t n = std::fread(buf.get(), 1, buf_size, f.get());
        if (n > 0) h.update(std::span<const std::byte>(buf.get(), n));
        if (n < buf_size) {
            if (std::ferror(f.get())) throw DataError("cannot read " + path.string() + ": read error");
            break;
        }
    }
    return fmt::format("{:016x}", h.digest());
}

FileIdentity file_identity(const std::filesystem::path& path, std::int64_t size_bytes, std::int64_t mtime_ns) {
    struct FileClose {
        void operator()(std::FILE* f) const noexcept { std::fclose(f); }
    };
    std::unique_ptr<std::FILE, FileClose> f(std::fopen(path.c_str(), "rb"));
    if (!f) throw DataError("cannot read " + path.string() + ": " + std::strerror(errno));
    Xxh64 h;
    const std::int64_t head[2] = {size_bytes, mtime_ns};
    h.update(std::as_bytes(std::span<const std::int64_t>(head)));
    std::vector<std::byte> buf;
    auto hash_range = [&](std::int64_t offset, std::int64_t n) {
        buf.resize(static_cast<std::size_t>(n));
        if (std::fseek(f.get(), static_cast<long>(offset), SEEK_SET) != 0 ||
            std::fread(buf.data(), 1, buf.size(), f.get()) != buf.size())
            throw DataError("cannot read " + path.string() + ": it is shorter than its size or unreadable");
        h.update(buf);
    };
    FileIdentity id;
    if (size_bytes <= quick_hash_whole_bytes) {
        hash_range(0, size_bytes);
        id.content_hash = fmt::format("{:016x}", xxh64(buf));  // the file's bytes, all of them
    } else {
        constexpr std::int64_t end_bytes = 64 * 1024, block = 4096, n_blocks = 16;
        hash_range(0, end_bytes);
        for (std::int64_t k = 1; k <= n_blocks; ++k)
            hash_range(end_bytes + k * (size_bytes - 2 * end_bytes - block) / (n_blocks + 1), block);
        hash_range(size_bytes - end_bytes, end_bytes);
    }
    id.quick_hash = fmt::format("q{:016x}", h.digest());
    return id;
}

std::string file_quick_hash(const std::filesystem::path& path, std::int64_t size_bytes, std::int64_t mtime_ns) {
    return file_identity(path, size_bytes, mtime_ns).quick_hash;
}

}  // namespace bdisp::db
