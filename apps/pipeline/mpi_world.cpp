#include "apps/pipeline/mpi_world.h"

// The C API only: Open MPI's deprecated C++ bindings would need libmpi_cxx.
#define OMPI_SKIP_MPICXX 1
#define MPICH_SKIP_MPICXX 1
#include <fmt/format.h>
#include <mpi.h>

#include <chrono>
#include <cstdlib>
#include <cstring>
#include <exception>
#include <thread>

#include "sim/core/error.h"

namespace photongate::app::mpi {
namespace {

bool g_active = false;  // MPI_Init called by us
int g_rank = 0, g_size = 1, g_local = 1;

bool launched_by_mpi() {
    // Open MPI's mpirun (and PMIx launchers: srun --mpi=pmix, prterun), PMI-1/2 launchers.
    for (const char* v : {"OMPI_COMM_WORLD_SIZE", "PMIX_RANK", "PMI_RANK", "PMI_SIZE"})
        if (const char* s = std::getenv(v); s && *s) return true;
    return false;
}

}  // namespace

void World::init(int& argc, char**& argv) {
    if (g_active || !launched_by_mpi()) return;
    // Only the main thread calls MPI (the simulation's worker threads never do).
    int provided = 0;
    MPI_Init_thread(&argc, &argv, MPI_THREAD_FUNNELED, &provided);
    g_active = true;
    MPI_Comm_rank(MPI_COMM_WORLD, &g_rank);
    MPI_Comm_size(MPI_COMM_WORLD, &g_size);
    MPI_Comm node;
    MPI_Comm_split_type(MPI_COMM_WORLD, MPI_COMM_TYPE_SHARED, g_rank, MPI_INFO_NULL, &node);
    MPI_Comm_size(node, &g_local);
    MPI_Comm_free(&node);
}

void World::finalize() {
    if (!g_active) return;
    MPI_Finalize();
    g_active = false;
}

void World::abort(int code) {
    if (g_active) MPI_Abort(MPI_COMM_WORLD, code);
    std::exit(code);
}

int World::rank() {
    return g_rank;
}
int World::size() {
    return g_size;
}
int World::local_size() {
    return g_local;
}

void World::barrier() {
    if (g_active) MPI_Barrier(MPI_COMM_WORLD);
}

bool World::all_ok(bool ok) {
    if (!g_active) return ok;
    // Non-blocking, polled with short sleeps: a rank that has finished its part (while rank 0
    // merges, say) leaves its core to the ranks still working instead of spinning in MPI.
    int mine = ok ? 1 : 0, all = 0, done = 0;
    MPI_Request request;
    MPI_Iallreduce(&mine, &all, 1, MPI_INT, MPI_MIN, MPI_COMM_WORLD, &request);
    for (MPI_Test(&request, &done, MPI_STATUS_IGNORE); !done;
         MPI_Test(&request, &done, MPI_STATUS_IGNORE))
        std::this_thread::sleep_for(std::chrono::milliseconds(1));
    return all == 1;
}

void World::sum(std::span<double> v) {
    if (g_active && !v.empty())
        MPI_Allreduce(MPI_IN_PLACE, v.data(), int(v.size()), MPI_DOUBLE, MPI_SUM, MPI_COMM_WORLD);
}

void World::sum(std::span<int64_t> v) {
    if (g_active && !v.empty())
        MPI_Allreduce(MPI_IN_PLACE, v.data(), int(v.size()), MPI_INT64_T, MPI_SUM, MPI_COMM_WORLD);
}

void World::collectively(const char* step_name, const std::function<void()>& step) {
    if (!g_active) return step();
    std::exception_ptr failed;
    try {
        step();
    } catch (...) {
        failed = std::current_exception();
    }
    if (all_ok(!failed)) return;
    if (failed) std::rethrow_exception(failed);
    throw ExternalError(
        "MPI", step_name,
        fmt::format("rank {} of {} stopped: another rank failed (its error is above)", g_rank,
                    g_size));
}

std::vector<std::string> World::gather(const std::string& bytes) {
    if (!g_active) return {bytes};
    int n = int(bytes.size());
    std::vector<int> sizes(static_cast<size_t>(g_size)), offsets(static_cast<size_t>(g_size));
    MPI_Gather(&n, 1, MPI_INT, sizes.data(), 1, MPI_INT, 0, MPI_COMM_WORLD);
    std::string all;
    if (g_rank == 0) {
        int total = 0;
        for (int r = 0; r < g_size; ++r) offsets[size_t(r)] = total, total += sizes[size_t(r)];
        all.resize(size_t(total));
    }
    MPI_Gatherv(bytes.data(), n, MPI_CHAR, all.data(), sizes.data(), offsets.data(), MPI_CHAR, 0,
                MPI_COMM_WORLD);
    std::vector<std::string> out;
    if (g_rank == 0)
        for (int r = 0; r < g_size; ++r)
            out.push_back(all.substr(size_t(offsets[size_t(r)]), size_t(sizes[size_t(r)])));
    return out;
}

}  // namespace photongate::app::mpi
