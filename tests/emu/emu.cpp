// bdem: the GPU kernels built for the host (see cuda_host_shim.h). Built by
// tests/gpu_emulation.rs, once with one thread per maintain block and once with the
// device's block size:
//   g++ -std=c++14 -O2 -ffp-contract=off -fPIC -shared -I kernels [-DBDEM_MAINT_THREADS=T] tests/emu/emu.cpp
#include "cuda_host_shim.h"
#ifndef BDEM_MAINT_THREADS
#define BDEM_MAINT_THREADS 1
#endif
#include "step.cu"
#include "maintain.cu"

#include <vector>

bdem_dim3 threadIdx, blockIdx, blockDim;
BdemEmuBlock bdem_emu_block;

namespace {
bool reversed = false; // run the threads of every launch in reverse order
struct MaintainArgs {
    Batch b;
    unsigned par;
} maintain_args;
std::vector<ucontext_t> fibers(BDEM_MAINT_THREADS);
std::vector<bool> done(BDEM_MAINT_THREADS);
const size_t STACK = 256 * 1024;
std::vector<char> stacks((size_t)BDEM_MAINT_THREADS * STACK);

void maintain_fiber() {
    bdem_maintain(maintain_args.b, maintain_args.par);
    done[bdem_emu_block.current] = true; // then uc_link returns to the block's loop
}

// One block of bdem_maintain: the threads as fibers, in rounds from barrier to barrier.
void run_maintain_block(const Batch& b, unsigned par) {
    maintain_args = MaintainArgs{b, par};
    BdemEmuBlock& blk = bdem_emu_block;
    for (unsigned t = 0; t < BDEM_MAINT_THREADS; ++t) {
        getcontext(&fibers[t]);
        fibers[t].uc_stack.ss_sp = &stacks[(size_t)t * STACK];
        fibers[t].uc_stack.ss_size = STACK;
        fibers[t].uc_link = &blk.main;
        makecontext(&fibers[t], maintain_fiber, 0);
        done[t] = false;
    }
    blk.fibers = fibers.data();
    unsigned live = BDEM_MAINT_THREADS;
    while (live > 0) {
        for (unsigned k = 0; k < BDEM_MAINT_THREADS; ++k) {
            const unsigned t = reversed ? BDEM_MAINT_THREADS - 1 - k : k;
            if (done[t]) {
                continue;
            }
            blk.current = t;
            threadIdx = bdem_dim3{t, 0, 0};
            swapcontext(&blk.main, &fibers[t]);
        }
        live = 0;
        for (unsigned t = 0; t < BDEM_MAINT_THREADS; ++t) {
            live += done[t] ? 0u : 1u;
        }
    }
    blk.fibers = nullptr;
}
} // namespace

// Thread order of the following launches: 0 as on the page, 1 reversed (blocks and
// threads of bdem_step, samples and threads of bdem_maintain).
extern "C" void emu_set_reversed(unsigned r) { reversed = r != 0; }

// Threads per bdem_maintain block this library was built with.
extern "C" unsigned emu_maintain_threads() { return BDEM_MAINT_THREADS; }

// __syncthreads calls so far (every thread's), a check that the blocks did meet.
extern "C" unsigned long long emu_barriers() { return bdem_emu_block.barriers; }

namespace {
// A kernel without barriers over `blocks` x `threads`, one thread after the other.
void run_flat(void (*kernel)(const Batch, unsigned), const Batch& b, unsigned par, unsigned blocks,
              unsigned threads) {
    blockDim = bdem_dim3{threads, 1, 1};
    for (unsigned kb = 0; kb < blocks; ++kb) {
        const unsigned k = reversed ? blocks - 1 - kb : kb;
        blockIdx = bdem_dim3{k, 0, 0};
        for (unsigned kt = 0; kt < threads; ++kt) {
            threadIdx = bdem_dim3{reversed ? threads - 1 - kt : kt, 0, 0};
            kernel(b, par);
        }
    }
}
} // namespace

// bdem_step over `blocks` x `threads` (the launch of gpu_batch.rs).
extern "C" void emu_step(Batch b, unsigned par, unsigned blocks, unsigned threads) {
    run_flat(bdem_step, b, par, blocks, threads);
}

// bdem_pairs, then (a separate call, as a separate launch) bdem_gather: the pair pass.
extern "C" void emu_pairs(Batch b, unsigned par, unsigned blocks, unsigned threads) {
    run_flat(bdem_pairs, b, par, blocks, threads);
}
extern "C" void emu_gather(Batch b, unsigned par, unsigned blocks, unsigned threads) {
    run_flat(bdem_gather, b, par, blocks, threads);
}

// bdem_maintain, one block per sample, BDEM_MAINT_THREADS threads per block.
extern "C" void emu_maintain(Batch b, unsigned par, unsigned samples) {
    blockDim = bdem_dim3{BDEM_MAINT_THREADS, 1, 1};
    for (unsigned ks = 0; ks < samples; ++ks) {
        blockIdx = bdem_dim3{reversed ? samples - 1 - ks : ks, 0, 0};
        if (BDEM_MAINT_THREADS == 1) {
            threadIdx = bdem_dim3{0, 0, 0};
            bdem_maintain(b, par);
        } else {
            run_maintain_block(b, par);
        }
    }
}
