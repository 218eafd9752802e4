// Rendering across processes (MPI, Open MPI): `mpirun -np N caustica
// render ...` runs N ranks of one render. Every rank loads the scene and
// plans alike; the shooting pass splits its photon paths into contiguous
// ranges of whole chunks, one per rank, and gathers every rank's photons in
// rank order (the single process's chunk order), so that each rank builds
// the same caches from the same list; the gathering pass gives each rank
// the tiles t with t mod N = rank; the films are summed (each pixel held by
// one rank, the others' zero) where the whole image is read and at the end,
// and rank 0 writes the outputs. For a fixed seed the image is the single
// process's, bit for bit (docs/scaling.md).
//
// Without MPI at build time (CAUSTICA_MPI off or Open MPI not found), or
// when the process was not started by mpirun, there is one rank and every
// collective below is the identity.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

namespace caustica::dist {

// Starts MPI when the process runs under mpirun (launched_by_mpi) and the
// build has it; else nothing. finalize() ends it (atexit too).
void init(int* argc, char*** argv);
void finalize();
// Ends every rank with `status` (MPI_Abort): a rank that fails cannot leave
// the others waiting in a collective. Returns without MPI running.
void abort_all(int status);

int rank();
int size();
// The ranks on this machine (Open MPI's OMPI_COMM_WORLD_LOCAL_SIZE), which
// share its memory: input_memory_budget divides by it.
int local_size();
// Whether mpirun (or srun) started this process: Open MPI's, PMI's or
// PMIx's variables in the environment.
bool launched_by_mpi();
inline bool root() { return rank() == 0; }
inline bool active() { return size() > 1; }
// Whether this build can distribute (CAUSTICA_MPI found Open MPI).
bool built_with_mpi();

// Every rank's count, on every rank, in rank order.
std::vector<uint64_t> allgather_counts(uint64_t mine);
// Every rank's elements, in rank order, gathered in place: `buffer` holds
// sum(counts) elements of `element_bytes`, this rank's already at its
// place (after the lower ranks'); the others' are written into theirs.
void allgather_in_place(void* buffer, const std::vector<uint64_t>& counts, size_t element_bytes);
// Element-wise sums (and maxima) over the ranks, in place, on every rank.
void allreduce_sum(double* data, size_t n);
void allreduce_sum(uint32_t* data, size_t n);
void allreduce_sum(uint64_t* data, size_t n);
void allreduce_max(float* data, size_t n);
void allreduce_max(double* data, size_t n);
void allreduce_min(uint64_t* data, size_t n);
// Under a time limit every rank decides alike from the same clock: the
// slowest rank's (the largest of every rank's `seconds`), and whether any
// rank saw `value`.
double slowest(double seconds);
bool any_rank(bool value);
// True when every rank holds the same value.
bool same_on_all(uint64_t value);
// How long MPI's start took on this rank (0 without MPI): a time limit
// keeps as much back for its end (MPI_Finalize and mpirun's own exit,
// measured at a fifth of it on this machine).
double init_seconds();
// The CPU seconds MPI's start used on this rank (0 without MPI): with
// init_seconds, left out of how much slower than its CPU time a rank runs.
double init_cpu_seconds();
// Bytes moved by the collectives above so far on this rank (what it sent
// plus what it received), and their wall time: stats.json's `mpi`.
uint64_t bytes_moved();
double seconds_in_collectives();

}  // namespace caustica::dist
