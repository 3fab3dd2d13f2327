#include "tools/mpi_session.hpp"

#include "core/error.hpp"

#include <fmt/format.h>

#if BDISP_WITH_MPI
#include <mpi.h>
#endif

#include <algorithm>
#include <chrono>
#include <climits>
#include <cstdint>
#include <cstdlib>
#include <string>
#include <thread>

namespace bdisp::tools {
namespace {

// The number of ranks an MPI launcher announces in the environment; 0 when none did.
int launcher_size() {
    for (const char* name : {"OMPI_COMM_WORLD_SIZE", "PMI_SIZE", "PMIX_SIZE"})
        if (const char* v = std::getenv(name)) return std::atoi(v);
    if (std::getenv("PMIX_RANK")) return 1;  // a size is not always given: MPI_Comm_size tells
    return 0;
}

#if BDISP_WITH_MPI
void check_mpi(int rc, const char* what) {
    if (rc == MPI_SUCCESS) return;
    char text[MPI_MAX_ERROR_STRING];
    int len = 0;
    MPI_Error_string(rc, text, &len);
    throw Error(fmt::format("MPI failed to {}: {}", what, std::string(text, static_cast<std::size_t>(len))));
}

// Waits for a request without spinning: OpenMPI's blocking calls poll the network at full speed,
// which on a machine with as many busy threads as cores takes a core from the decoding threads
// (measured: 2 ranks at 0.75 of one on 2 loaded cores, docs/benchmarks.md). A file takes tens of
// milliseconds or more to decode, so polling every 0.05..2 ms costs nothing in latency.
void wait_for(MPI_Request& request, const char* what) {
    auto pause = std::chrono::microseconds(50);
    for (;;) {
        int done = 0;
        check_mpi(MPI_Test(&request, &done, MPI_STATUS_IGNORE), what);
        if (done) return;
        std::this_thread::sleep_for(pause);
        pause = std::min(pause * 2, std::chrono::microseconds(2000));
    }
}

// Point-to-point messages on MPI_COMM_WORLD, tag 0: MPI keeps the order of the messages between two
// ranks on one communicator and tag, which the pipeline relies on.
class MpiPeers final : public pipeline::Peers {
public:
    MpiPeers(int rank, int size) : m_rank(rank), m_size(size) {}
    int rank() const override { return m_rank; }
    int size() const override { return m_size; }
    void send(int to, const std::string& bytes) override {
        if (bytes.size() > static_cast<std::size_t>(INT_MAX))
            throw DataError(fmt::format("rank {} has {} bytes to send to rank {}, more than one MPI message holds",
                                        m_rank, bytes.size(), to));
        MPI_Request request;
        check_mpi(MPI_Isend(bytes.data(), static_cast<int>(bytes.size()), MPI_BYTE, to, 0, MPI_COMM_WORLD, &request),
                  "send to a rank");
        wait_for(request, "send to a rank");
    }
    std::string receive(int from) override {
        MPI_Status status;
        auto pause = std::chrono::microseconds(50);
        for (;;) {
            int arrived = 0;
            check_mpi(MPI_Iprobe(from, 0, MPI_COMM_WORLD, &arrived, &status), "wait for a rank");
            if (arrived) break;
            std::this_thread::sleep_for(pause);
            pause = std::min(pause * 2, std::chrono::microseconds(2000));
        }
        int n = 0;
        check_mpi(MPI_Get_count(&status, MPI_BYTE, &n), "size a message");
        std::string bytes(static_cast<std::size_t>(n), '\0');
        check_mpi(MPI_Recv(bytes.data(), n, MPI_BYTE, from, 0, MPI_COMM_WORLD, MPI_STATUS_IGNORE),
                  "receive from a rank");
        return bytes;
    }
    std::string broadcast(const std::string& bytes) override {
        std::uint64_t n = bytes.size();
        MPI_Request request;
        check_mpi(MPI_Ibcast(&n, 1, MPI_UINT64_T, 0, MPI_COMM_WORLD, &request), "broadcast");
        wait_for(request, "broadcast");
        if (n > static_cast<std::uint64_t>(INT_MAX))
            throw DataError(fmt::format("rank 0 has {} bytes to broadcast, more than one MPI message holds", n));
        std::string out = m_rank == 0 ? bytes : std::string(n, '\0');
        check_mpi(MPI_Ibcast(out.data(), static_cast<int>(n), MPI_BYTE, 0, MPI_COMM_WORLD, &request), "broadcast");
        wait_for(request, "broadcast");
        return out;
    }

private:
    int m_rank, m_size;
};
#endif

}  // namespace

MpiSession::MpiSession([[maybe_unused]] int& argc, [[maybe_unused]] char**& argv) {
    const int announced = launcher_size();
    if (announced == 0) return;
#if BDISP_WITH_MPI
    int provided = 0;
    check_mpi(MPI_Init_thread(&argc, &argv, MPI_THREAD_FUNNELED, &provided), "start");
    m_started = true;
    MPI_Comm_rank(MPI_COMM_WORLD, &m_rank);
    MPI_Comm_size(MPI_COMM_WORLD, &m_size);
    m_peers = std::make_unique<MpiPeers>(m_rank, m_size);
#else
    if (announced > 1)
        throw Error(
            fmt::format("started by an MPI launcher with {} ranks, but this bdisp was built without MPI "
                        "(cmake -DBDISP_MPI=ON with libopenmpi-dev installed); run it as one process",
                        announced));
#endif
}

MpiSession::~MpiSession() {
#if BDISP_WITH_MPI
    if (!m_started) return;
    // A rank done before the others waits here without spinning (MPI_Finalize would poll).
    MPI_Request request;
    if (m_size > 1 && MPI_Ibarrier(MPI_COMM_WORLD, &request) == MPI_SUCCESS) {
        try {
            wait_for(request, "wait for the other ranks");
        } catch (const Error&) {
        }
    }
    MPI_Finalize();
#endif
}

void MpiSession::abort(int exit_code) {
#if BDISP_WITH_MPI
    if (m_started) MPI_Abort(MPI_COMM_WORLD, exit_code);
#endif
    std::_Exit(exit_code);
}

}  // namespace bdisp::tools
