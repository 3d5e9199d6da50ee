// bdem: the GPU kernels built for the host, one thread at a time (see cuda_host_shim.h).
// Built by tests/gpu_emulation.rs:
//   g++ -std=c++14 -O2 -ffp-contract=off -fPIC -shared -I kernels tests/emu/emu.cpp
#include "cuda_host_shim.h"
#define BDEM_MAINT_THREADS 1
#include "step.cu"
#include "maintain.cu"

bdem_dim3 threadIdx, blockIdx, blockDim;

// bdem_step over `blocks` x `threads` (the launch of gpu_batch.rs).
extern "C" void emu_step(Batch b, unsigned par, unsigned blocks, unsigned threads) {
    blockDim = bdem_dim3{threads, 1, 1};
    for (unsigned k = 0; k < blocks; ++k) {
        blockIdx = bdem_dim3{k, 0, 0};
        for (unsigned t = 0; t < threads; ++t) {
            threadIdx = bdem_dim3{t, 0, 0};
            bdem_step(b, par);
        }
    }
}

// bdem_maintain, one block per sample, one thread per block.
extern "C" void emu_maintain(Batch b, unsigned par, unsigned samples) {
    blockDim = bdem_dim3{1, 1, 1};
    threadIdx = bdem_dim3{0, 0, 0};
    for (unsigned s = 0; s < samples; ++s) {
        blockIdx = bdem_dim3{s, 0, 0};
        bdem_maintain(b, par);
    }
}
