#pragma once
// bdisp under mpirun (or srun): MPI is started when an MPI launcher started the process, and the
// ranks talk through pipeline::Peers. Built with BDISP_MPI=ON only; without it a launch by mpirun
// with more than one rank is refused (each rank would write the catalog). docs/cluster.md.

#include "pipeline/ingest_run.hpp"

#include <memory>

namespace bdisp::tools {

class MpiSession {
public:
    /// Starts MPI (MPI_Init_thread, funneled: only the calling thread talks MPI) when the
    /// environment is an MPI launcher's (OMPI_COMM_WORLD_SIZE, PMI_SIZE or PMIX_RANK); otherwise a
    /// session of one process. Throws Error when started by a launcher with more than one rank in
    /// a build without MPI.
    MpiSession(int& argc, char**& argv);
    ~MpiSession();  ///< MPI_Finalize
    MpiSession(const MpiSession&) = delete;
    MpiSession& operator=(const MpiSession&) = delete;

    int rank() const noexcept { return m_rank; }
    int size() const noexcept { return m_size; }
    /// The other ranks; null for a session of one process.
    pipeline::Peers* peers() noexcept { return m_size > 1 ? m_peers.get() : nullptr; }
    /// Ends every rank with `exit_code` (MPI_Abort): an error on one rank must not leave the others
    /// waiting for it.
    [[noreturn]] void abort(int exit_code);

private:
    int m_rank = 0;
    int m_size = 1;
    bool m_started = false;
    std::unique_ptr<pipeline::Peers> m_peers;
};

}  // namespace bdisp::tools
