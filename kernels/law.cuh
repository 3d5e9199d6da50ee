// bdem: the contact and bond law of docs/model.md §3 as a CUDA device function.
//
// This is a line-by-line transcription of `evaluate_pair` in src/physics/law/pair.rs, with
// `rotate_spring` and `coulomb_limit` of src/physics/law/tangential.rs and the checks of
// src/physics/law/normal.rs. Every expression keeps the Rust order of operations, so that with
// `--fmad=false` (no fused multiply-add contraction) each double operation rounds exactly
// as on the CPU: + - * / and sqrt are correctly rounded IEEE operations on both sides,
// negation and copysign are exact. tests/gpu_parity.rs checks the result bit by bit.
//
// The structs match the `#[repr(C)]` Rust structs: `ContactParams`, `PairState`
// (src/physics/law/pair.rs), `Vec2` (src/physics/math.rs), `PairInput` and `KernelPairOutcome`
// (src/backend/mod.rs). The static_asserts at the end state their sizes and offsets;
// tests/kernel_layout.rs reads these same lines and checks them against the Rust side.
//
// Units are SI throughout (m, m/s, s, N, N/m), as in the Rust code.
#pragma once

// offsetof: NVRTC has neither <cstddef> nor a usable offsetof builtin, so the offset
// asserts below are compiled by nvcc (and host compilers) only; NVRTC checks the sizes and
// alignments, and tests/kernel_layout.rs recomputes every offset from the declarations.
#if !defined(__CUDACC_RTC__)
#include <cstddef>
#define BDEM_OFFSETOF(T, f) offsetof(T, f)
#endif

// A 2-vector (x, y). Not double2: double2 is 16-byte aligned, Vec2 is 8-byte aligned.
struct vec2 {
    double x, y;
};

// Parameters of the law for one class of pairs (Rust: law::ContactParams).
struct ContactParams {
    double k_r;        // normal stiffness in compression (N/m)
    double k_a;        // normal stiffness of a bond in tension (N/m)
    double k_t;        // tangential stiffness (N/m)
    double d_crit;     // bond length (m)
    double mu;         // Coulomb friction coefficient (-)
    unsigned rotation; // 0 keep-norm (the paper's rule), 1 plain projection
    unsigned _pad;
};

// History a pair carries from step to step (Rust: law::PairState).
struct PairState {
    vec2 xi;          // tangential spring (m)
    unsigned bonded;  // 1 while the pair holds an intact bond
    unsigned _pad;
};

// Inputs of one pair evaluation (Rust: backend::PairInput).
struct PairInput {
    vec2 d;             // r_i - r_j (m)
    vec2 v_rel;         // v_i - v_j, half-step velocities (m/s)
    double radius_sum;  // R_i + R_j (m)
    double tau;         // time step (s)
    unsigned param;     // index into the ContactParams table
    unsigned _pad;
};

#define BDEM_BROKE_NONE 0
#define BDEM_BROKE_TENSION 1
#define BDEM_BROKE_SHEAR 2

// What bdem_evaluate_pair returns (Rust: backend::KernelPairOutcome).
struct PairOutcome {
    vec2 force;     // force on i from j (N)
    double f_n;     // normal force (N), > 0 repulsive
    double delta;   // overlap R_i + R_j - |d| (m)
    vec2 normal;    // unit normal from j to i (zero for coincident centres)
    int broke;      // BDEM_BROKE_NONE, _TENSION or _SHEAR
    int _pad;
};

// Layout contract, checked against the Rust structs by tests/kernel_layout.rs.
static_assert(sizeof(vec2) == 16, "vec2 layout");
static_assert(alignof(vec2) == 8, "vec2 layout");
static_assert(sizeof(ContactParams) == 48, "ContactParams layout");
static_assert(alignof(ContactParams) == 8, "ContactParams layout");
static_assert(sizeof(PairState) == 24, "PairState layout");
static_assert(alignof(PairState) == 8, "PairState layout");
static_assert(sizeof(PairInput) == 56, "PairInput layout");
static_assert(alignof(PairInput) == 8, "PairInput layout");
static_assert(sizeof(PairOutcome) == 56, "PairOutcome layout");
static_assert(alignof(PairOutcome) == 8, "PairOutcome layout");
#ifdef BDEM_OFFSETOF
static_assert(BDEM_OFFSETOF(vec2, x) == 0, "vec2 layout");
static_assert(BDEM_OFFSETOF(vec2, y) == 8, "vec2 layout");
static_assert(BDEM_OFFSETOF(ContactParams, k_r) == 0, "ContactParams layout");
static_assert(BDEM_OFFSETOF(ContactParams, k_a) == 8, "ContactParams layout");
static_assert(BDEM_OFFSETOF(ContactParams, k_t) == 16, "ContactParams layout");
static_assert(BDEM_OFFSETOF(ContactParams, d_crit) == 24, "ContactParams layout");
static_assert(BDEM_OFFSETOF(ContactParams, mu) == 32, "ContactParams layout");
static_assert(BDEM_OFFSETOF(ContactParams, rotation) == 40, "ContactParams layout");
static_assert(BDEM_OFFSETOF(ContactParams, _pad) == 44, "ContactParams layout");
static_assert(BDEM_OFFSETOF(PairState, xi) == 0, "PairState layout");
static_assert(BDEM_OFFSETOF(PairState, bonded) == 16, "PairState layout");
static_assert(BDEM_OFFSETOF(PairState, _pad) == 20, "PairState layout");
static_assert(BDEM_OFFSETOF(PairInput, d) == 0, "PairInput layout");
static_assert(BDEM_OFFSETOF(PairInput, v_rel) == 16, "PairInput layout");
static_assert(BDEM_OFFSETOF(PairInput, radius_sum) == 32, "PairInput layout");
static_assert(BDEM_OFFSETOF(PairInput, tau) == 40, "PairInput layout");
static_assert(BDEM_OFFSETOF(PairInput, param) == 48, "PairInput layout");
static_assert(BDEM_OFFSETOF(PairInput, _pad) == 52, "PairInput layout");
static_assert(BDEM_OFFSETOF(PairOutcome, force) == 0, "PairOutcome layout");
static_assert(BDEM_OFFSETOF(PairOutcome, f_n) == 16, "PairOutcome layout");
static_assert(BDEM_OFFSETOF(PairOutcome, delta) == 24, "PairOutcome layout");
static_assert(BDEM_OFFSETOF(PairOutcome, normal) == 32, "PairOutcome layout");
static_assert(BDEM_OFFSETOF(PairOutcome, broke) == 48, "PairOutcome layout");
static_assert(BDEM_OFFSETOF(PairOutcome, _pad) == 52, "PairOutcome layout");
#endif

// ---- vector helpers: the operators of src/physics/math.rs, component by component ----

__device__ __forceinline__ vec2 bdem_vec2(double x, double y) {
    vec2 r;
    r.x = x;
    r.y = y;
    return r;
}
__device__ __forceinline__ vec2 bdem_zero() { return bdem_vec2(0.0, 0.0); }
// a + b
__device__ __forceinline__ vec2 bdem_add(vec2 a, vec2 b) { return bdem_vec2(a.x + b.x, a.y + b.y); }
// a - b
__device__ __forceinline__ vec2 bdem_sub(vec2 a, vec2 b) { return bdem_vec2(a.x - b.x, a.y - b.y); }
// a * s
__device__ __forceinline__ vec2 bdem_scale(vec2 a, double s) { return bdem_vec2(a.x * s, a.y * s); }
// a / s (a true division per component, as Vec2 / Real)
__device__ __forceinline__ vec2 bdem_div(vec2 a, double s) { return bdem_vec2(a.x / s, a.y / s); }
// a . b = a.x b.x + a.y b.y
__device__ __forceinline__ double bdem_dot(vec2 a, vec2 b) { return a.x * b.x + a.y * b.y; }
// |a|^2
__device__ __forceinline__ double bdem_norm2(vec2 a) { return bdem_dot(a, a); }
// |a|
__device__ __forceinline__ double bdem_norm(vec2 a) { return sqrt(bdem_norm2(a)); }
// a turned by +90 degrees: (-y, x)
__device__ __forceinline__ vec2 bdem_perp(vec2 a) { return bdem_vec2(-a.y, a.x); }

// ---- src/physics/law/tangential.rs ----

// rotate_spring: turns xi into the plane normal to the unit vector n. keep_norm: the
// paper's rule, sign(xi . t) |xi| t (computed with copysign); otherwise plain projection
// (xi . t) t. A spring with xi . t == 0 becomes zero under keep-norm.
__device__ __forceinline__ vec2 bdem_rotate_spring(vec2 xi, vec2 n, bool keep_norm) {
    const vec2 t = bdem_perp(n);
    const double s = bdem_dot(xi, t);
    if (!keep_norm) {
        return bdem_scale(t, s);
    }
    if (s == 0.0) {
        return bdem_zero();
    }
    return bdem_scale(t, copysign(bdem_norm(xi), s));
}

// coulomb_limit: f0 = -k_t xi; sticking (|f0| <= mu f_n) keeps xi and gives f0;
// sliding gives f_t = mu f_n f0/|f0| and resets xi = -f_t/k_t.
__device__ __forceinline__ void bdem_coulomb_limit(vec2 xi, double k_t, double mu, double f_n,
                                                   vec2* force, vec2* xi_out) {
    const vec2 f0 = bdem_scale(xi, -k_t);
    const double f0_norm2 = bdem_norm2(f0);
    const double limit = mu * f_n;
    if (f0_norm2 <= limit * limit) {
        *force = f0;
        *xi_out = xi;
        return;
    }
    const vec2 f_t = bdem_scale(f0, limit / sqrt(f0_norm2));
    *force = f_t;
    *xi_out = bdem_scale(f_t, -1.0 / k_t);
}

// bond_breaks_in_shear: |xi| >= d_crit, compared as squares.
__device__ __forceinline__ bool bdem_breaks_in_shear(vec2 xi, double d_crit) {
    return bdem_norm2(xi) >= d_crit * d_crit;
}

// ---- src/physics/law/normal.rs ----

__device__ __forceinline__ double bdem_unbonded_normal_force(double delta, double k_r) {
    return delta > 0.0 ? k_r * delta : 0.0;
}
__device__ __forceinline__ double bdem_bonded_normal_force(double delta, double k_r, double k_a) {
    return delta > 0.0 ? k_r * delta : k_a * delta;
}
__device__ __forceinline__ bool bdem_breaks_in_tension(double delta, double d_crit) {
    return delta <= -d_crit;
}

__device__ __forceinline__ void bdem_set_outcome(PairOutcome* out, vec2 force, double f_n, double delta,
                                                 vec2 normal, int broke) {
    out->force = force;
    out->f_n = f_n;
    out->delta = delta;
    out->normal = normal;
    out->broke = broke;
    out->_pad = 0;
}

// ---- src/physics/law/pair.rs: evaluate_pair ----

// Evaluates the law of docs/model.md §3 for one pair in one step and updates its history `st`.
// d = r_i - r_j (m), radius_sum = R_i + R_j (m), v_rel = v_i - v_j (m/s), tau the time
// step (s). See the Rust documentation of `evaluate_pair` for the order of the checks.
__device__ __forceinline__ void bdem_evaluate_pair(const ContactParams* p, vec2 d, double radius_sum,
                                                   vec2 v_rel, double tau, PairState* st,
                                                   PairOutcome* out) {
    const double dist2 = bdem_norm2(d);
    if (dist2 <= 0.0) {
        bdem_set_outcome(out, bdem_zero(), 0.0, radius_sum, bdem_zero(), BDEM_BROKE_NONE);
        return;
    }
    const double dist = sqrt(dist2);
    const vec2 n = bdem_div(d, dist);
    const double delta = radius_sum - dist;
    const bool keep_norm = p->rotation != 1u; // RotationRule::Project = 1
    int broke = BDEM_BROKE_NONE;

    if (st->bonded != 0u) {
        if (bdem_breaks_in_tension(delta, p->d_crit)) {
            st->bonded = 0u;
            st->xi = bdem_zero();
            bdem_set_outcome(out, bdem_zero(), 0.0, delta, n, BDEM_BROKE_TENSION);
            return;
        }
        const vec2 v_t = bdem_sub(v_rel, bdem_scale(n, bdem_dot(n, v_rel)));
        const vec2 xi = bdem_add(bdem_rotate_spring(st->xi, n, keep_norm), bdem_scale(v_t, tau));
        if (!bdem_breaks_in_shear(xi, p->d_crit)) {
            const double f_n = bdem_bonded_normal_force(delta, p->k_r, p->k_a);
            st->xi = xi;
            bdem_set_outcome(out, bdem_sub(bdem_scale(n, f_n), bdem_scale(xi, p->k_t)), f_n, delta, n,
                             BDEM_BROKE_NONE);
            return;
        }
        // Shear break: from this step on an ordinary frictional contact.
        st->bonded = 0u;
        st->xi = xi;
        broke = BDEM_BROKE_SHEAR;
        if (delta <= 0.0) {
            st->xi = bdem_zero();
            bdem_set_outcome(out, bdem_zero(), 0.0, delta, n, broke);
            return;
        }
        const double f_n = bdem_unbonded_normal_force(delta, p->k_r);
        vec2 c_force, c_xi;
        bdem_coulomb_limit(xi, p->k_t, p->mu, f_n, &c_force, &c_xi);
        st->xi = c_xi;
        bdem_set_outcome(out, bdem_add(bdem_scale(n, f_n), c_force), f_n, delta, n, broke);
        return;
    }

    if (delta <= 0.0) {
        st->xi = bdem_zero();
        bdem_set_outcome(out, bdem_zero(), 0.0, delta, n, broke);
        return;
    }
    const double f_n = bdem_unbonded_normal_force(delta, p->k_r);
    const vec2 v_t = bdem_sub(v_rel, bdem_scale(n, bdem_dot(n, v_rel)));
    const vec2 xi = bdem_add(bdem_rotate_spring(st->xi, n, keep_norm), bdem_scale(v_t, tau));
    vec2 c_force, c_xi;
    bdem_coulomb_limit(xi, p->k_t, p->mu, f_n, &c_force, &c_xi);
    st->xi = c_xi;
    bdem_set_outcome(out, bdem_add(bdem_scale(n, f_n), c_force), f_n, delta, n, broke);
}
