// The simulate stage over MPI ranks (DESIGN §9), as `mpirun -np N photongate simulate` runs it.
#pragma once

#include <filesystem>
#include <string>

#include "sim/sim_config.h"
#include "sim/sim_stage.h"

namespace photongate::app {

struct DistributedSimulateOptions {
    std::filesystem::path output;  // the cube; each rank's scratch files sit beside it
    int threads = 0;               // per rank; 0 = this machine's cores shared by its ranks
    bool progress = false;         // rank 0 reports progress
};

// `mpirun -np N photongate simulate`: rank r simulates share r of the pulses (contiguous, by
// index) into a spool file next to the output (the directory must be shared by the ranks, as
// on any cluster file system); once every rank knows where its spans and values start in the
// cube, each compresses the cube chunks that lie inside its share; rank 0 then writes the cube
// from the spools, taking those chunks instead of compressing them again (only the chunks
// across share edges are compressed there). The cube is the bytes a one-process run writes.
// On one process (no launcher) it is the same path with one share: the spool, the chunks
// compressed from it and the merge, which is how the tests reach it without mpirun.
// Returns every rank's figures merged on rank 0 (this rank's elsewhere).
sim::SimulateStats simulate_distributed(const sim::SimConfig& cfg, const std::string& config_json,
                                        const DistributedSimulateOptions& opt);

}  // namespace photongate::app
