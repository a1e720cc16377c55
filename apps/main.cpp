// photongate: one binary, one command per stage. Exit codes: 0 ok, 1 usage or config error,
// 2 input or external error, 3 internal error.
#include <fmt/format.h>
#include <malloc.h>

#include <cstdio>
#include <new>
#include <string>
#include <vector>

#include "apps/cli.h"
#include "apps/pipeline/mpi_world.h"
#include "sim/core/error.h"
#include "sim/core/interrupt.h"

int main(int argc, char** argv) {
    using namespace photongate;
    // The stages allocate and free buffers of 0.1–4 MiB per chunk and per pulse (cube chunks,
    // deflate streams, span buffers). glibc's defaults return such memory to the kernel and
    // fault it in again on the next allocation (15 % of an MPI rank's time went to page
    // faults): keep blocks up to 32 MiB in the heap and trim its top only past 256 MiB free.
    mallopt(M_MMAP_THRESHOLD, 32 << 20);
    mallopt(M_TRIM_THRESHOLD, 256 << 20);
    // Ctrl-C, kill or a closed terminal remove the partial outputs before the process dies.
    install_interrupt_cleanup();
    // Under mpirun/srun this process is one MPI rank; finalised however main returns.
    app::mpi::World::init(argc, argv);
    struct Finalize {
        ~Finalize() { app::mpi::World::finalize(); }
    } finalize;
    // Messages of ranks other than 0 say whose they are; their info lines are left to rank 0.
    const std::string who =
        app::mpi::World::rank() > 0
            ? fmt::format("rank {} of {}: ", app::mpi::World::rank(), app::mpi::World::size())
            : "";
    try {
        return app::run_command_line(std::vector<std::string>(argv + 1, argv + argc));
    } catch (const Error& e) {
        std::fprintf(stderr, "%s%s\n", who.c_str(), e.what());
        return e.exit_code();
    } catch (const std::bad_alloc&) {
        std::fprintf(stderr, "%sinternal error: out of memory\n", who.c_str());
        return 3;
    } catch (const std::exception& e) {
        std::fprintf(stderr, "%sinternal error: %s\n", who.c_str(), e.what());
        return 3;
    }
}
