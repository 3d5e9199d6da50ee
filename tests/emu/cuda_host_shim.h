// bdem: just enough of CUDA's device vocabulary to compile kernels/step.cu and
// kernels/maintain.cu as host C++ (g++ -std=c++14 -ffp-contract=off), for the host
// emulation of the GPU pipeline (tests/emu/emu.cpp, tests/gpu_emulation.rs).
//
// The emulation runs every thread of a block one after the other. That is exact for
// bdem_step (no thread reads what another writes in the same launch: the buffers are
// double-buffered) and, with BDEM_MAINT_THREADS = 1, for bdem_maintain (its one thread
// does every strided loop in full and the tree reductions are empty), so __syncthreads
// has nothing to wait for. Atomics are plain read-modify-writes (one thread at a time).
// With -ffp-contract=off every double operation rounds as IEEE on x86-64 (SSE2), as on
// the GPU with --fmad=false and in Rust.
#pragma once
#include <cmath>
#include <cstring>

#define __device__
#define __global__
#define __host__
#define __shared__ static
#define __forceinline__ inline
#define __restrict__ __restrict
#define __launch_bounds__(x)

struct bdem_dim3 {
    unsigned x, y, z;
};
extern bdem_dim3 threadIdx, blockIdx, blockDim;

inline void __syncthreads() {}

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
