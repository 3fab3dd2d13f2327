#include "ingest/isolated_decoder.hpp"

#include "core/error.hpp"
#include "core/wire.hpp"

#include <fmt/format.h>

#include <fcntl.h>
#include <poll.h>
#include <signal.h>
#include <spawn.h>
#include <sys/mman.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <chrono>
#include <cstring>
#include <new>
#include <optional>
#include <tuple>

extern char** environ;

namespace bdisp::ingest {

namespace {

// Frames on the socket: type (1 byte), payload length (8 bytes, host order: both ends are the
// same binary), payload (ingest/wire.hpp). Parent -> worker: 'Q' a request (its kind, 1 byte, then
// its payload). Worker -> parent: 'W' ready (once, after start), 'R' the result, 'E' the error.
// The number of the message about to be read is not a frame (a system call or three per message
// on both sides): the worker stores it in a page both processes map (a memfd on the worker's fd 4),
// which the supervisor reads when the worker dies or runs out of time. A worker without that page
// sends 'M' frames instead.
constexpr int progress_fd = 4;
static_assert(std::atomic<long>::is_always_lock_free, "the progress page is shared by two processes");
std::string frame(char type, const std::string& payload) {
    std::string f(1, type);
    const std::uint64_t n = payload.size();
    f.append(reinterpret_cast<const char*>(&n), sizeof n);
    return f + payload;
}

bool write_all(int fd, const std::string& s) {
    std::size_t done = 0;
    while (done < s.size()) {
        const ssize_t n = ::send(fd, s.data() + done, s.size() - done, MSG_NOSIGNAL);
        if (n < 0 && errno == EINTR) continue;
        if (n <= 0) return false;
        done += static_cast<std::size_t>(n);
    }
    return true;
}

// Reads n bytes; deadline empty: block. Returns false at the end of the stream or on an error,
// and sets timed_out when the deadline passed.
bool read_all(int fd, char* p, std::size_t n, const std::optional<std::chrono::steady_clock::time_point>& deadline,
              bool& timed_out) {
    std::size_t done = 0;
    while (done < n) {
        if (deadline) {
            const auto left =
                std::chrono::duration_cast<std::chrono::milliseconds>(*deadline - std::chrono::steady_clock::now())
                    .count();
            if (left <= 0) {
                timed_out = true;
                return false;
            }
            pollfd pfd{fd, POLLIN, 0};
            const int r = ::poll(&pfd, 1, static_cast<int>(std::min<long long>(left, 1 << 30)));
            if (r < 0 && errno == EINTR) continue;
            if (r < 0) return false;
            if (r == 0) continue;  // deadline checked above
        }
        const ssize_t got = ::recv(fd, p + done, n - done, 0);
        if (got < 0 && errno == EINTR) continue;
        if (got <= 0) return false;
        done += static_cast<std::size_t>(got);
    }
    return true;
}

bool read_frame(int fd, char& type, std::string& payload,
                const std::optional<std::chrono::steady_clock::time_point>& deadline, bool& timed_out) {
    char head[9];
    if (!read_all(fd, head, sizeof head, deadline, timed_out)) return false;
    type = head[0];
    std::uint64_t n = 0;
    std::memcpy(&n, head + 1, sizeof n);
    if (n > (std::uint64_t{1} << 34)) return false;
    payload.resize(n);
    return read_all(fd, payload.data(), n, deadline, timed_out);
}

void put_result(wire::Writer& o, const FileDecodeResult& r) {
    o.str(r.path);
    o.raw<long>(r.n_messages);
    o.raw<long>(r.n_used);
    o.raw<long>(r.n_skipped);
    o.raw<std::uint64_t>(r.skip_reasons.size());
    for (const auto& [reason, n] : r.skip_reasons) {
        o.str(reason);
        o.raw<long>(n);
    }
    o.raw<std::uint64_t>(r.notes.size());
    for (const auto& n : r.notes) o.str(n);
    wire::put_field_values(o, r.values);
    o.str(r.content_hash);
}

FileDecodeResult get_result(wire::Reader& in) {
    FileDecodeResult r;
    r.path = in.str();
    r.n_messages = in.raw<long>();
    r.n_used = in.raw<long>();
    r.n_skipped = in.raw<long>();
    const auto n_reasons = in.raw<std::uint64_t>();
    for (std::uint64_t i = 0; i < n_reasons; ++i) {
        std::string reason = in.str();
        r.skip_reasons[reason] = in.raw<long>();
    }
    const auto n_notes = in.raw<std::uint64_t>();
    for (std::uint64_t i = 0; i < n_notes; ++i) r.notes.push_back(in.str());
    r.values = wire::get_field_values(in);
    r.content_hash = in.str();
    return r;
}

std::string signal_text(int sig) {
    const char* abbrev = ::sigabbrev_np(sig);
    return abbrev ? fmt::format("signal {}, SIG{}", sig, abbrev) : fmt::format("signal {}", sig);
}

}  // namespace

struct WorkerPool::Worker {
    pid_t pid = -1;
    int fd = -1;
    std::atomic<long>* progress = nullptr;  // the message number the worker is at (shared page)

    ~Worker() {
        stop(false);
        if (progress) ::munmap(progress, sizeof(std::atomic<long>));
    }
    /// Closes the socket (the worker exits at its end) or kills it, and reaps it.
    /// Returns the wait status.
    int stop(bool kill) {
        int status = 0;
        if (fd >= 0) ::close(fd);
        fd = -1;
        if (pid > 0) {
            if (kill) ::kill(pid, SIGKILL);
            while (::waitpid(pid, &status, 0) < 0 && errno == EINTR) {
            }
        }
        pid = -1;
        return status;
    }
};

WorkerPool::WorkerPool(IsolationOptions isolation) : m_isolation(std::move(isolation)) {
    if (!(m_isolation.timeout_s > 0.0))
        throw DataError(fmt::format("the decode timeout {} s must be positive", m_isolation.timeout_s));
}

WorkerPool::~WorkerPool() = default;

long WorkerPool::n_workers_started() const {
    std::lock_guard lock(m_mutex);
    return m_started;
}

std::string WorkerPool::call(char kind, const std::string& payload, const std::string& file) const {
    std::unique_ptr<Worker> w;
    {
        std::lock_guard lock(m_mutex);
        if (!m_idle.empty()) {
            w = std::move(m_idle.back());
            m_idle.pop_back();
        }
    }
    if (!w) {
        int sv[2];
        if (::socketpair(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC, 0, sv) != 0)
            throw DataError(fmt::format("cannot start a decoding worker for {}: {}", file, std::strerror(errno)));
        // The progress page: a memfd mapped here and in the worker (fd 4 there).
        const int page = ::memfd_create("bdisp-decode-progress", MFD_CLOEXEC | MFD_ALLOW_SEALING);
        void* shared = MAP_FAILED;
        if (page >= 0 && ::ftruncate(page, sizeof(std::atomic<long>)) == 0)
            shared = ::mmap(nullptr, sizeof(std::atomic<long>), PROT_READ | PROT_WRITE, MAP_SHARED, page, 0);
        posix_spawn_file_actions_t fa;
        posix_spawn_file_actions_init(&fa);
        posix_spawn_file_actions_adddup2(&fa, sv[1], 3);  // dup2 clears close-on-exec on fd 3
        if (shared != MAP_FAILED) posix_spawn_file_actions_adddup2(&fa, page, progress_fd);
        const std::string exe = m_isolation.worker_executable.string();
        std::string arg1 = "decode-worker";
        char* argv[] = {const_cast<char*>(exe.c_str()), arg1.data(), nullptr};
        pid_t pid = -1;
        const int rc = ::posix_spawn(&pid, exe.c_str(), &fa, nullptr, argv, environ);
        posix_spawn_file_actions_destroy(&fa);
        ::close(sv[1]);
        if (page >= 0) ::close(page);
        if (rc != 0) {
            if (shared != MAP_FAILED) ::munmap(shared, sizeof(std::atomic<long>));
            ::close(sv[0]);
            throw DataError(
                fmt::format("cannot start the decoding worker {} for {}: {}", exe, file, std::strerror(rc)));
        }
        w = std::make_unique<Worker>();
        w->pid = pid;
        w->fd = sv[0];
        if (shared != MAP_FAILED) w->progress = new (shared) std::atomic<long>(1);
        {
            std::lock_guard lock(m_mutex);
            ++m_started;
        }
        // The worker says 'W' once started: the file's timeout does not count the start of a
        // process on a loaded machine (its first file's does count ecCodes loading the definitions
        // that file needs, about 0.1 s).
        const auto ready_by = std::chrono::steady_clock::now() + std::chrono::seconds(120);
        char type = 0;
        std::string reply;
        bool timed_out = false;
        if (!read_frame(w->fd, type, reply, ready_by, timed_out) || type != 'W') {
            w->stop(true);
            throw DataError(fmt::format("the decoding worker {} did not start (for {})", exe, file));
        }
    }

    long message = 1;  // the message the worker is at
    if (w->progress) w->progress->store(1);
    auto at_message = [&] { return w->progress ? w->progress->load() : message; };
    auto died = [&]() -> DataError {
        const int status = w->stop(false);
        message = at_message();
        if (WIFSIGNALED(status))
            return DataError(
                fmt::format("ecCodes crashed on message {} of {} ({})", message, file, signal_text(WTERMSIG(status))));
        return DataError(fmt::format("the decoding worker of {} stopped at message {} (exit status {})", file, message,
                                     WIFEXITED(status) ? WEXITSTATUS(status) : -1));
    };
    if (!write_all(w->fd, frame('Q', std::string(1, kind) + payload))) throw died();

    const auto deadline =
        std::chrono::steady_clock::now() + std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                                               std::chrono::duration<double>(m_isolation.timeout_s));
    for (;;) {
        char type = 0;
        std::string reply;
        bool timed_out = false;
        if (!read_frame(w->fd, type, reply, deadline, timed_out)) {
            if (timed_out) {
                message = at_message();
                w->stop(true);
                throw DataError(fmt::format("decoding {} stopped after {:g} s (at message {})", file,
                                            m_isolation.timeout_s, message));
            }
            throw died();
        }
        wire::Reader in(reply);
        if (type == 'M') {
            message = in.raw<long>();
            continue;
        }
        auto give_back = [&] {
            std::lock_guard lock(m_mutex);
            m_idle.push_back(std::move(w));
        };
        if (type == 'R') {
            give_back();
            return reply;
        }
        if (type == 'E') {
            const unsigned error_kind = in.u8();
            const int rc = in.raw<int>();
            const long index = in.raw<long>();
            std::string efile = in.str(), key = in.str(), what = in.str();
            give_back();
            if (error_kind == 1) throw GribError(what, rc, std::move(efile), index, std::move(key));
            if (error_kind == 3) throw DataError(fmt::format("decoding {} failed: {}", file, what));
            throw DataError(what);
        }
        w->stop(true);
        throw DataError(fmt::format("the decoding worker of {} sent an unknown reply", file));
    }
}

IsolatedDecoder::IsolatedDecoder(double site_lat_deg, double site_lon_deg, DecodeOptions options,
                                 IsolationOptions isolation)
    : IsolatedDecoder(site_lat_deg, site_lon_deg, options, std::make_shared<const WorkerPool>(std::move(isolation))) {}

IsolatedDecoder::IsolatedDecoder(double site_lat_deg, double site_lon_deg, DecodeOptions options,
                                 std::shared_ptr<const WorkerPool> workers)
    : m_sites{{site_lat_deg, site_lon_deg}}, m_options(options), m_workers(std::move(workers)) {
    (void)SiteDecoder(m_sites, options);  // the same checks of the site, here
}

IsolatedDecoder::IsolatedDecoder(std::vector<SitePosition> sites, DecodeOptions options, IsolationOptions isolation)
    : m_sites(std::move(sites)),
      m_options(options),
      m_workers(std::make_shared<const WorkerPool>(std::move(isolation))) {
    (void)SiteDecoder(m_sites, options);
}

FileDecodeResult IsolatedDecoder::decode_file(const std::filesystem::path& path,
                                              const std::optional<ReferenceWindow>& window) const {
    SitesDecodeResult r = decode_sites(path, window);
    if (!r.errors.front().empty()) throw DataError(r.errors.front());
    return std::move(r.sites.front());
}

SitesDecodeResult IsolatedDecoder::decode_sites(const std::filesystem::path& path,
                                                const std::optional<ReferenceWindow>& window) const {
    wire::Writer q;
    q.raw<std::uint64_t>(m_sites.size());
    for (const SitePosition& s : m_sites) {
        q.raw(s.lat_deg);
        q.raw(s.lon_deg);
    }
    q.u8(m_options.interp == InterpMethod::nearest ? 1 : 0);
    q.u8(m_options.analysis_from_step0 ? 1 : 0);
    q.str(path.string());
    q.u8(window ? 1 : 0);
    q.raw<std::int64_t>(window ? window->first_s : 0);
    q.raw<std::int64_t>(window ? window->last_s : 0);
    const std::string result = m_workers->call(site_decode_request, q.bytes(), path.string());
    wire::Reader in(result);
    SitesDecodeResult r;
    const auto n = in.raw<std::uint64_t>();
    if (n != m_sites.size())
        throw DataError(
            fmt::format("the decoding worker of {} sent {} sites' results for {}", path.string(), n, m_sites.size()));
    for (std::uint64_t i = 0; i < n; ++i) {
        r.sites.push_back(get_result(in));
        r.errors.push_back(in.str());
    }
    return r;
}

namespace {

// The site decode in the worker; the decoder (and its weight and concept caches) is kept while the
// sites and options stay the same.
WorkerHandler site_decode_handler() {
    auto decoder = std::make_shared<std::optional<SiteDecoder>>();
    auto last = std::make_shared<std::tuple<std::vector<double>, DecodeOptions>>();
    return [decoder, last](const std::string& payload, const std::function<void(long)>& on_message) {
        wire::Reader in(payload);
        const auto n_sites = in.raw<std::uint64_t>();
        if (n_sites == 0 || n_sites > (payload.size() / (2 * sizeof(double))))
            throw DataError(fmt::format("the decoding worker got a request for {} sites", n_sites));
        std::vector<SitePosition> sites(n_sites);
        std::vector<double> positions;
        for (auto& s : sites) {
            s.lat_deg = in.raw<double>();
            s.lon_deg = in.raw<double>();
            positions.push_back(s.lat_deg);
            positions.push_back(s.lon_deg);
        }
        DecodeOptions options;
        options.interp = in.u8() == 1 ? InterpMethod::nearest : InterpMethod::bilinear;
        options.analysis_from_step0 = in.u8() == 1;
        const std::string path = in.str();
        std::optional<ReferenceWindow> window;
        const bool has_window = in.u8() == 1;
        const auto first_s = in.raw<std::int64_t>();
        const auto last_s = in.raw<std::int64_t>();
        if (has_window) window = ReferenceWindow{first_s, last_s};
        auto& [lpos, lopt] = *last;
        if (!*decoder || positions != lpos || options.interp != lopt.interp ||
            options.analysis_from_step0 != lopt.analysis_from_step0) {
            decoder->emplace(sites, options);
            *last = {positions, options};
        }
        const SitesDecodeResult r = (*decoder)->decode_sites(path, on_message, window);
        wire::Writer o;
        o.raw<std::uint64_t>(r.sites.size());
        for (std::size_t i = 0; i < r.sites.size(); ++i) {
            put_result(o, r.sites[i]);
            o.str(r.errors[i]);
        }
        return o.take();
    };
}

}  // namespace

int run_decode_worker(int fd, const std::map<char, WorkerHandler>& handlers) {
    // ecCodes' definitions are loaded as the files need them, as in the ingest process. Loading both
    // editions' concepts before the first file (as this did) put their files first in ecCodes' list
    // of parsed definition files, which it searches linearly for every template of every message:
    // +0.28 s of grib_find_action_file in an ingest of 21,312 GRIB1 messages (perf; docs/benchmarks.md).
    std::map<char, WorkerHandler> all = handlers;
    all[site_decode_request] = site_decode_handler();
    if (!write_all(fd, frame('W', {}))) return 0;
    // Only a memfd answers F_GET_SEALS: an fd 4 inherited from elsewhere is never written to.
    void* shared = ::fcntl(progress_fd, F_GET_SEALS) >= 0
                       ? ::mmap(nullptr, sizeof(std::atomic<long>), PROT_READ | PROT_WRITE, MAP_SHARED, progress_fd, 0)
                       : MAP_FAILED;
    auto* progress = shared != MAP_FAILED ? static_cast<std::atomic<long>*>(shared) : nullptr;
    const auto on_message = [fd, progress](long index) {
        if (progress) {
            progress->store(index, std::memory_order_relaxed);
            return;
        }
        wire::Writer m;
        m.raw(index);
        (void)write_all(fd, frame('M', m.bytes()));
    };
    for (;;) {
        char type = 0;
        std::string request;
        bool timed_out = false;
        if (!read_frame(fd, type, request, std::nullopt, timed_out) || type != 'Q' || request.empty()) return 0;
        const auto handler = all.find(request[0]);
        std::string result;
        char reply = 'R';
        try {
            if (handler == all.end())
                throw DataError(fmt::format("the decoding worker has no request of kind '{}'", request[0]));
            result = handler->second(request.substr(1), on_message);
        } catch (const std::exception& e) {
            reply = 'E';
            wire::Writer o;
            const auto* g = dynamic_cast<const GribError*>(&e);
            o.u8(g ? 1 : dynamic_cast<const Error*>(&e) ? 0 : 3);
            o.raw<int>(g ? g->rc() : 0);
            o.raw<long>(g ? g->message_index() : 0);
            o.str(g ? g->file() : std::string());
            o.str(g ? g->key() : std::string());
            o.str(e.what());
            result = o.take();
        }
        if (!write_all(fd, frame(reply, result))) return 0;
    }
}

}  // namespace bdisp::ingest
