// bdem: velocity Verlet of eq. (2), docs/model.md §4, as device functions: the transcription of
// src/physics/integrate.rs (same operations, same order, so that with --fmad=false every double
// rounds as on the CPU).
#pragma once
#include "law.cuh"

// First half of a step of a dynamic particle: v <- v + tau/2 a, then r <- r + tau v.
__device__ __forceinline__ void bdem_half_kick_drift(vec2* r, vec2* v, vec2 a, double tau) {
    *v = bdem_add(*v, bdem_scale(a, 0.5 * tau));
    *r = bdem_add(*r, bdem_scale(*v, tau));
}

// Drift of a prescribed particle (a wall): r <- r + tau v.
__device__ __forceinline__ void bdem_prescribed_drift(vec2* r, vec2 v, double tau) {
    *r = bdem_add(*r, bdem_scale(v, tau));
}

// Second half of a step: v <- v + tau/2 a with the new acceleration.
__device__ __forceinline__ void bdem_final_kick(vec2* v, vec2 a, double tau) {
    *v = bdem_add(*v, bdem_scale(a, 0.5 * tau));
}

// sign(x) with sign(0) = 0 (src/physics/damping.rs `sign0`).
__device__ __forceinline__ double bdem_sign0(double x) {
    return x > 0.0 ? 1.0 : (x < 0.0 ? -1.0 : x * 0.0);
}

// Cundall's local damping force (src/physics/damping.rs `local_force`): per component
// -alpha |f_k| sign(v_k), f the unbalanced force (N), v the half-step velocity (m/s).
__device__ __forceinline__ vec2 bdem_local_damping(vec2 f, vec2 v, double alpha) {
    return bdem_vec2(-(alpha * fabs(f.x)) * bdem_sign0(v.x), -(alpha * fabs(f.y)) * bdem_sign0(v.y));
}

// The acceleration of a dynamic particle under local damping (src/physics/system.rs `evaluate`):
// fg = f + g m, a = (fg + local(fg, v, alpha)) * (1/m).
__device__ __forceinline__ vec2 bdem_acceleration_local(vec2 f, vec2 g, double m, vec2 v, double alpha,
                                                        double inv_m) {
    const vec2 fg = bdem_add(f, bdem_scale(g, m));
    return bdem_scale(bdem_add(fg, bdem_local_damping(fg, v, alpha)), inv_m);
}

// The acceleration of a dynamic particle from its contact and bond force f, gravity g and
// the viscous damping -c v (src/physics/system.rs `evaluate`): a = ((f + g m) - v c) / m, as
// ((f + g m) - v c) * (1/m).
__device__ __forceinline__ vec2 bdem_acceleration(vec2 f, vec2 g, double m, vec2 v, double c, double inv_m) {
    const vec2 total = bdem_sub(bdem_add(f, bdem_scale(g, m)), bdem_scale(v, c));
    return bdem_scale(total, inv_m);
}
