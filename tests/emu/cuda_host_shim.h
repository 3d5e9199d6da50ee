// bdem: just enough of CUDA's device vocabulary to compile kernels/step.cu and
// kernels/maintain.cu as host C++ (g++ -std=c++14 -ffp-contract=off), for the host
// emulation of the GPU pipeline (tests/emu/emu.cpp, tests/gpu_emulation.rs).
//
// bdem_step has no barrier and no thread reads what another writes in the same launch
// (the buffers are double-buffered), so its threads run one after the other, in either
// order. bdem_maintain is a block of BDEM_MAINT_THREADS threads that meet at __syncthreads:
// with BDEM_MAINT_THREADS = 1 its one thread does every strided loop in full and the tree
// reductions are empty; with more, each emulated thread is a fiber (ucontext) with its own
// stack, and the block runs in rounds: every live thread, in thread order (or reversed),
// runs until its next __syncthreads or its end, then the next round starts. That is the
// semantics of a barrier; a kernel that read another thread's write without a barrier
// between them would see a different value in one of the two orders, which the tests
// compare. __shared__ variables are function statics (one block runs at a time), atomics
// plain read-modify-writes (one thread runs at a time). With -ffp-contract=off every
// double operation rounds as IEEE on x86-64 (SSE2), as on the GPU with --fmad=false and
// in Rust.
#pragma once
#include <cmath>
#include <cstring>
#include <ucontext.h>

#define __device__
#define __global__
#define __host__
#define __shared__ static
#define __forceinline__ inline
#define __restrict__ __restrict
#define __launch_bounds__(...)

struct bdem_dim3 {
    unsigned x, y, z;
};
extern bdem_dim3 threadIdx, blockIdx, blockDim;

// The fibers of the block being run (tests/emu/emu.cpp); `fibers` is null outside a
// multi-thread block, where __syncthreads has nothing to wait for.
struct BdemEmuBlock {
    ucontext_t main;
    ucontext_t* fibers;
    unsigned current;
    unsigned long long barriers; // __syncthreads calls, all threads (a statistic for the tests)
};
extern BdemEmuBlock bdem_emu_block;

inline void __syncthreads() {
    BdemEmuBlock& b = bdem_emu_block;
    if (b.fibers != nullptr) {
        b.barriers += 1;
        swapcontext(&b.fibers[b.current], &b.main);
    }
}

inline unsigned atomicAdd(unsigned* p, unsigned v) {
    const unsigned old = *p;
    *p = old + v;
    return old;
}
inline unsigned atomicMax(unsigned* p, unsigned v) {
    const unsigned old = *p;
    if (v > old) *p = v;
    return old;
}
inline unsigned long long atomicMax(unsigned long long* p, unsigned long long v) {
    const unsigned long long old = *p;
    if (v > old) *p = v;
    return old;
}
inline long long __double_as_longlong(double d) {
    long long r;
    std::memcpy(&r, &d, sizeof r);
    return r;
}
inline double __longlong_as_double(long long v) {
    double r;
    std::memcpy(&r, &v, sizeof r);
    return r;
}
inline unsigned min(unsigned a, unsigned b) { return a < b ? a : b; }
using std::floor;
using std::fmax;
using std::fmin;
using std::isfinite;
using std::sqrt;
