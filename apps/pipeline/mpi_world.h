// This process's place among MPI ranks (Open MPI, DESIGN §9). photongate is one MPI program
// when a launcher started it (mpirun, mpiexec, srun: PMIx/PMI variables in the environment)
// and a plain single process otherwise, so the binary needs no separate MPI build and a
// desktop run never touches MPI. Commands that split their work (simulate: pulses; study:
// points) ask World for their share; every other command refuses to run on more than one rank.
//
// Collectives are called by every rank at the same points; a rank that fails still reaches
// them (all_ok), so a failure on one rank stops all of them with an error instead of a hang.
#pragma once

#include <cstdint>
#include <functional>
#include <span>
#include <string>
#include <vector>

namespace photongate::app::mpi {

class World {
  public:
    // Initialises MPI when a launcher started this process (once, from main); a no-op otherwise.
    static void init(int& argc, char**& argv);
    // Finalises MPI if init() started it.
    static void finalize();
    // Ends every rank at once with `code` (for an error outside the collectives).
    [[noreturn]] static void abort(int code);

    static int rank();
    static int size();
    // Ranks on this machine (cores are shared among them).
    static int local_size();
    static bool distributed() { return size() > 1; }

    static void barrier();
    // True on every rank when every rank passed true.
    static bool all_ok(bool ok);
    // Element-wise sums over ranks, result on every rank.
    static void sum(std::span<double> v);
    static void sum(std::span<int64_t> v);
    // Runs `step` on every rank, then agrees: if it threw anywhere, every rank throws (the
    // failing ranks their own error, the others one saying which step stopped), so no rank is
    // left waiting in a later collective. Without MPI it is just step().
    static void collectively(const char* step_name, const std::function<void()>& step);
    // Every rank's bytes, concatenated in rank order, on rank 0 (empty elsewhere).
    static std::vector<std::string> gather(const std::string& bytes);
};

}  // namespace photongate::app::mpi
