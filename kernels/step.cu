// bdem: one time step of every particle of a batch: contact and bond forces, the gather,
// the final kick of this step, the record contributions, and the half kick and drift of
// the next step. One thread per particle; no atomics on any floating-point value.
//
// What a step does, for particle i of sample s (the CPU's System::step, src/physics/system.rs):
//
// 1. the law (kernels/law.cuh, bonded and unbonded pairs alike) on each listed pair of i,
//    at the positions r^{n+1} and half-step velocities v^{n+1/2} of buffer `par`. Every pair
//    (a, b), a < b, is evaluated in its canonical order (d = r_a - r_b, v_a - v_b, the
//    history of the pair's slot in a's list), so both ends see bit-identical forces;
//    only the lower end writes the new history (into buffer par ^ 1) and records a break;
// 2. the gather in the CPU's order: f = 0, + f_ij over the neighbours j > i ascending,
//    then - f_ji over the neighbours j < i ascending;
// 3. a^{n+1} = ((f + g m) - v c)/m, v^{n+1} = v^{n+1/2} + tau/2 a^{n+1} (dynamic
//    particles; walls have a = 0 and their velocity is prescribed);
// 4. at a record step: the state (snap_*) and the per-particle terms of the record sums;
// 5. the first half of the next step: v^{n+3/2} = v^{n+1} + tau/2 a^{n+1},
//    r^{n+2} = r^{n+1} + tau v^{n+3/2} (walls: r += tau v), written to buffer par ^ 1, and
//    the squared displacement since the last neighbour build into the sample's maximum
//    (an integer atomicMax on the bits of a non-negative double: exact and order-free).
//
// Two ways to launch it, the same operations in the same order, so the same bits
// (src/backend/gpu_batch.rs `GpuOptions::pair_pass`):
// - fused, `bdem_step` alone: each thread also evaluates the pairs of its neighbours j < i
//   (from the history in j's slot), so every pair is evaluated at both ends;
// - pair pass, `bdem_pairs` then `bdem_gather`: bdem_pairs evaluates each pair once, at its
//   lower end, and stores its force (and, at a record step, its normal and overlap) in
//   the pair's canonical slot and in its twin, the slot of the pair in the upper end's
//   list (Batch::pair_force, pair_geom, nb_twin); bdem_gather does steps 2 to 5, reading
//   the stored forces from i's own slots.
//
// With --fmad=false the operations round as on the CPU, so the trajectory is the CPU's bit
// for bit (tests/gpu_step_parity.rs).
#include "batch.cuh"
#include "integrate.cuh"

// Adds the P&C term of one pair to particle `me`'s stress sum s[0..4] = (xx, xy, yx, yy):
// (n (R_me - delta/2)) (x) f, with n and f the canonical normal and force of the pair
// (src/physics/system.rs `pc_stress_sum`: the branch of either end, paired with the force on the
// lower end).
__device__ __forceinline__ void bdem_stress_term(double* s, vec2 n, double r_me, double delta, vec2 f) {
    const vec2 b = bdem_scale(n, r_me - 0.5 * delta);
    s[0] += b.x * f.x;
    s[1] += b.x * f.y;
    s[2] += b.y * f.x;
    s[3] += b.y * f.y;
}

// The record terms of one pair of particle `me` (either end): its P&C stress term (material
// particles, pairs with a force) into c[0..4] and its overlap into the maximum c[7].
__device__ __forceinline__ void bdem_pair_contrib(double* c, bool material, vec2 force, vec2 n, double r_me, double delta) {
    if (material && (force.x != 0.0 || force.y != 0.0)) {
        bdem_stress_term(c, n, r_me, delta, force);
    }
    c[7] = fmax(c[7], delta);
}

// Threads per block of bdem_step, bdem_pairs and bdem_gather (Rust:
// backend::gpu_batch::STEP_BLOCK) and the least number of blocks of bdem_step (of
// bdem_pairs) an SM should hold at once: the register budget per thread follows, 65536 /
// (BDEM_STEP_BLOCK x BDEM_STEP_MIN_BLOCKS). A tuning knob
// (BDEM_KERNEL_DEFINES=BDEM_STEP_MIN_BLOCKS=N, src/backend/cuda.rs); it changes register
// allocation only, never an operation, so the results are the same bits.
#define BDEM_STEP_BLOCK 128
#ifndef BDEM_STEP_MIN_BLOCKS
#define BDEM_STEP_MIN_BLOCKS 1
#endif
#ifndef BDEM_PAIRS_MIN_BLOCKS
#define BDEM_PAIRS_MIN_BLOCKS BDEM_STEP_MIN_BLOCKS
#endif
// 1: each loop over the neighbours loads the next slot's index (and canonical slot)
// ahead; 0: when the slot is reached. A tuning knob like the one above: the same
// operations either way.
#ifndef BDEM_STEP_PREFETCH
#define BDEM_STEP_PREFETCH 1
#endif
// The pair pass's exchange of forces. 1: bdem_pairs stores each pair's force (and record
// geometry) twice, in its canonical slot and in its twin (nb_twin, the slot of the lower
// end in the upper end's list), so that bdem_gather reads only i's own slots, a row of
// consecutive slots per warp and no index; 0: stored once, in the canonical slot, which
// bdem_gather finds through nb_twin for the pairs j < i (one dependent, scattered load).
// A tuning knob like the ones above: the same values summed in the same order. 0 is the
// default since the H100 hold of 2026-12-21 evening (docs/performance.md): the pair pass
// without twin stores ran at 2.98e9 particle-steps/s at 400 samples, with them at 2.51e9
// (the noon hold), the fused step at 2.68e9: the stores saved outweigh the scattered loads.
#ifndef BDEM_PAIRS_TWIN
#define BDEM_PAIRS_TWIN 0
#endif

// What every kernel of the step knows of particle i, read once at its start.
struct StepParticle {
    const SampleParams* sp;
    SampleState* st;
    unsigned fl;           // BDEM_FLAG_* of i
    double tau;            // time step (s)
    unsigned long long step; // the step taken now (1-based)
    bool rec;              // a record step (or the last step of this run)
    bool material, bond_i; // flags of i
    unsigned n, split;     // neighbours of i, how many of them have a smaller index
    unsigned first, stride; // slot k of i: first + k * stride
};

// The start of every kernel of the step for thread i: false when the thread has nothing
// to do (no particle, or its sample has stopped). Inactive particles are left to the
// caller. The pair pass reads `stop` in bdem_pairs and again in bdem_gather: both agree
// only because no kernel between them (bdem_pairs itself included) sets it; a change that
// stops a sample inside bdem_pairs must make bdem_gather skip it too.
__device__ __forceinline__ bool bdem_step_begin(const Batch& b, unsigned i, StepParticle* p) {
    if (i >= b.n_particles) {
        return false;
    }
    const unsigned s = b.sample_of[i];
    p->st = &b.st[s];
    if (p->st->stop != BDEM_STOP_RUNNING) {
        return false;
    }
    p->sp = &b.sp[s];
    p->fl = b.flags[i];
    return true;
}

// The rest of StepParticle, for an active particle.
__device__ __forceinline__ void bdem_step_particle(const Batch& b, unsigned i, StepParticle* p) {
    const SampleParams* sp = p->sp;
    p->tau = sp->dt;
    p->step = p->st->step + 1;
    p->rec = (p->step % sp->interval == 0) || (p->step >= sp->max_steps);
    p->material = (p->fl & BDEM_FLAG_MATERIAL) != 0;
    p->bond_i = (p->fl & BDEM_FLAG_BONDABLE) != 0;
    p->n = b.nb_count[i];
    p->split = b.nb_split[i];
    p->first = bdem_slot_first(sp, b.m, i);
    p->stride = bdem_slot_stride(sp);
}

// The pair (i, j), j > i, in slot `slot` of i's list, which i owns: the law in canonical
// order, the new history into s_out, a bond break into the sample's events and counters.
__device__ __forceinline__ void bdem_owned_pair(const Batch& b, const StepParticle& p, unsigned par, unsigned i,
                                                unsigned j, unsigned slot, vec2 ri, vec2 vi, double r_i,
                                                const vec2* __restrict__ pos, const vec2* __restrict__ vel,
                                                const PairState* __restrict__ s_in, PairState* __restrict__ s_out,
                                                PairOutcome* o) {
    const SampleParams* sp = p.sp;
    SampleState* st = p.st;
    const unsigned fj = b.flags[j];
    const ContactParams* cp = &sp->law[(p.bond_i && (fj & BDEM_FLAG_BONDABLE)) ? 0 : 1];
    const vec2 rj = pos[j];
    PairState ps = s_in[slot];
    bdem_evaluate_pair(cp, bdem_sub(ri, rj), r_i + b.radius[j], bdem_sub(vi, vel[j]), p.tau, &ps, o);
    s_out[slot] = ps;
    if (o->broke != BDEM_BROKE_NONE) {
        const unsigned bond = b.bond_id[slot];
        if (bond != BDEM_NO_BOND) {
            const unsigned e = atomicAdd(&st->n_events, 1u);
            if (e < sp->ev_capacity) {
                const double rw = sp->wall_radius;
                const double h = (st->y_top_pre[par] - rw) - (sp->y_bottom + rw);
                BreakEvent ev;
                ev.step = p.step;
                ev.i = i;
                ev.j = j;
                ev.bond = bond;
                ev.mode = (unsigned)o->broke;
                ev.mid = bdem_scale(bdem_add(ri, rj), 0.5);
                ev.strain = (sp->h0 - h) / sp->h0;
                b.events[sp->ev_offset + e] = ev;
            } else {
                st->error = BDEM_ERR_EVENT_CAPACITY;
            }
            atomicAdd(o->broke == BDEM_BROKE_TENSION ? &st->broken_tension : &st->broken_shear, 1u);
        }
    }
}

// Steps 3 to 5 for particle i with its gathered force f and record terms c.
__device__ __forceinline__ void bdem_step_finish(const Batch& b, const StepParticle& p, unsigned par, unsigned i,
                                                 vec2 ri, vec2 vi, vec2 f, double* c, vec2* __restrict__ pos_out,
                                                 vec2* __restrict__ vel_out) {
    const SampleParams* sp = p.sp;
    const unsigned fl = p.fl;
    const double tau = p.tau;
    const bool dynamic = (fl & BDEM_FLAG_DYNAMIC) != 0;
    vec2 a = bdem_zero();
    if (dynamic) {
        a = sp->local_alpha > 0.0
                ? bdem_acceleration_local(f, sp->gravity, b.mass[i], vi, sp->local_alpha, b.inv_mass[i])
                : bdem_acceleration(f, sp->gravity, b.mass[i], vi, b.damping[i], b.inv_mass[i]);
        bdem_final_kick(&vi, a, tau);
    }
    if (p.rec) {
        b.snap_pos[i] = ri;
        b.snap_vel[i] = vi;
        b.snap_acc[i] = a;
        b.snap_force[i] = f;
        c[4] = (fl & BDEM_FLAG_TOP) ? f.y : 0.0;
        c[5] = p.material ? 0.5 * b.mass[i] * bdem_norm2(vi) : 0.0;
        c[6] = dynamic ? bdem_norm2(vi) : 0.0;
        double* out = b.contrib + (size_t)i * BDEM_CONTRIB;
        for (int k = 0; k < BDEM_CONTRIB; ++k) {
            out[k] = c[k];
        }
    }
    if (i == sp->top) {
        p.st->y_top_pre[par ^ 1u] = ri.y; // the strain of the next step's break records
    }
    vec2 r = ri;
    if (dynamic) {
        bdem_half_kick_drift(&r, &vi, a, tau);
    } else {
        bdem_prescribed_drift(&r, vi, tau);
    }
    pos_out[i] = r;
    vel_out[i] = vi;
    const double d2 = bdem_norm2(bdem_sub(r, b.ref_pos[i]));
    atomicMax(&p.st->disp2_bits, (unsigned long long)__double_as_longlong(d2));
}

// Declares the buffers of a step as __restrict__ locals: pos and vel (read, buffer par),
// pos_out and vel_out (written, buffer par ^ 1). Chosen with selects, not b.pos[par]: a
// dynamic index into a kernel parameter would copy the parameter block to local memory.
// Locals rather than a struct, so that the loads of pos and vel may take the read-only
// data path (measured with ptxas: half of them lose it when the pointers pass through a
// struct).
#define BDEM_STEP_BUFFERS(b, par)                                       \
    const vec2* __restrict__ pos = (par) ? (b).pos[1] : (b).pos[0];     \
    const vec2* __restrict__ vel = (par) ? (b).vel[1] : (b).vel[0];     \
    vec2* __restrict__ pos_out = (par) ? (b).pos[0] : (b).pos[1];       \
    vec2* __restrict__ vel_out = (par) ? (b).vel[0] : (b).vel[1]

// The start of bdem_step and bdem_gather for thread i, given the buffers of the step
// (read `par`, write `par ^ 1`): StepParticle, r_i and v_i. False when the thread has
// nothing (more) to do: no particle, a stopped sample, or an inactive particle (copied
// into the other buffer as it is).
__device__ __forceinline__ bool bdem_step_start(const Batch& b, unsigned i, const vec2* __restrict__ pos,
                                                const vec2* __restrict__ vel, vec2* __restrict__ pos_out,
                                                vec2* __restrict__ vel_out, StepParticle* p, vec2* ri, vec2* vi) {
    if (!bdem_step_begin(b, i, p)) {
        return false;
    }
    *ri = pos[i];
    *vi = vel[i];
    if (!(p->fl & BDEM_FLAG_ACTIVE)) {
        pos_out[i] = *ri;
        vel_out[i] = *vi;
        return false;
    }
    bdem_step_particle(b, i, p);
    return true;
}

// Visits i's neighbours j > i in ascending order: visit(slot, j), with j = 0 when
// WithJ is false (nothing loaded). With BDEM_STEP_PREFETCH the index of the next slot is
// loaded while the current one is visited (one round trip to memory less per pair; the
// same operations).
template <bool WithJ, class Visit>
__device__ __forceinline__ void bdem_upper_neighbours(const Batch& b, const StepParticle& p, Visit visit) {
    const unsigned n = p.n, split = p.split, first = p.first, stride = p.stride;
    unsigned j_next = (WithJ && BDEM_STEP_PREFETCH && split < n) ? b.nb_j[first + split * stride] : 0u;
    for (unsigned k = split; k < n; ++k) {
        const unsigned slot = first + k * stride;
        unsigned j = 0u;
        if (WithJ && BDEM_STEP_PREFETCH) {
            j = j_next;
            if (k + 1 < n) {
                j_next = b.nb_j[slot + stride];
            }
        } else if (WithJ) {
            j = b.nb_j[slot];
        }
        visit(slot, j);
    }
}

// Visits i's neighbours j < i in ascending order: visit(j, canon), canon the pair's
// slot in j's list, with j = 0 when WithJ is false; the prefetch as above.
template <bool WithJ, class Visit>
__device__ __forceinline__ void bdem_lower_neighbours(const Batch& b, const StepParticle& p, Visit visit) {
    const unsigned split = p.split, first = p.first, stride = p.stride;
    unsigned j_next = (WithJ && BDEM_STEP_PREFETCH && split > 0) ? b.nb_j[first] : 0u;
    unsigned c_next = (BDEM_STEP_PREFETCH && split > 0) ? b.nb_twin[first] : 0u;
    for (unsigned k = 0; k < split; ++k) {
        const unsigned slot = first + k * stride;
        unsigned j = 0u, canon;
        if (BDEM_STEP_PREFETCH) {
            j = j_next;
            canon = c_next;
            if (k + 1 < split) {
                if (WithJ) {
                    j_next = b.nb_j[slot + stride];
                }
                c_next = b.nb_twin[slot + stride];
            }
        } else {
            if (WithJ) {
                j = b.nb_j[slot];
            }
            canon = b.nb_twin[slot];
        }
        visit(j, canon);
    }
}

// The fused step: steps 1 to 5, every pair of i evaluated by this thread.
extern "C" __global__ void __launch_bounds__(BDEM_STEP_BLOCK, BDEM_STEP_MIN_BLOCKS) bdem_step(const Batch b, unsigned par) {
    const unsigned i = blockIdx.x * blockDim.x + threadIdx.x;
    BDEM_STEP_BUFFERS(b, par);
    StepParticle p;
    vec2 ri, vi;
    if (!bdem_step_start(b, i, pos, vel, pos_out, vel_out, &p, &ri, &vi)) {
        return;
    }
    const double r_i = b.radius[i];
    const PairState* __restrict__ s_in = par ? b.state[1] : b.state[0];
    PairState* __restrict__ s_out = par ? b.state[0] : b.state[1];

    vec2 f = bdem_zero();
    double c[BDEM_CONTRIB] = {0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, -BDEM_INF};
    // Neighbours j > i: this thread owns the pair (history, breaks).
    bdem_upper_neighbours<true>(b, p, [&](unsigned slot, unsigned j) {
        PairOutcome o;
        bdem_owned_pair(b, p, par, i, j, slot, ri, vi, r_i, pos, vel, s_in, s_out, &o);
        f = bdem_add(f, o.force);
        if (p.rec) {
            bdem_pair_contrib(c, p.material, o.force, o.normal, r_i, o.delta);
        }
    });
    // Neighbours j < i: the pair belongs to j; evaluate it as j does, subtract its force.
    bdem_lower_neighbours<true>(b, p, [&](unsigned j, unsigned canon) {
        const unsigned fj = b.flags[j];
        const ContactParams* cp = &p.sp->law[(p.bond_i && (fj & BDEM_FLAG_BONDABLE)) ? 0 : 1];
        PairState ps = s_in[canon];
        PairOutcome o;
        bdem_evaluate_pair(cp, bdem_sub(pos[j], ri), b.radius[j] + r_i, bdem_sub(vel[j], vi), p.tau, &ps, &o);
        f = bdem_sub(f, o.force);
        if (p.rec) {
            bdem_pair_contrib(c, p.material, o.force, o.normal, r_i, o.delta);
        }
    });
    bdem_step_finish(b, p, par, i, ri, vi, f, c, pos_out, vel_out);
}

// The pair pass, step 1 only: each pair evaluated once, by its lower end i, its force (and
// at a record step its normal and overlap) stored in its canonical slot for bdem_gather.
extern "C" __global__ void __launch_bounds__(BDEM_STEP_BLOCK, BDEM_PAIRS_MIN_BLOCKS) bdem_pairs(const Batch b, unsigned par) {
    const unsigned i = blockIdx.x * blockDim.x + threadIdx.x;
    StepParticle p;
    if (!bdem_step_begin(b, i, &p) || !(p.fl & BDEM_FLAG_ACTIVE)) {
        return;
    }
    bdem_step_particle(b, i, &p);
    if (p.split >= p.n) {
        return;
    }
    // (bdem_pairs writes no position: the buffers spelled out, not BDEM_STEP_BUFFERS.)
    const vec2* __restrict__ pos = par ? b.pos[1] : b.pos[0];
    const vec2* __restrict__ vel = par ? b.vel[1] : b.vel[0];
    const PairState* __restrict__ s_in = par ? b.state[1] : b.state[0];
    PairState* __restrict__ s_out = par ? b.state[0] : b.state[1];
    const vec2 ri = pos[i];
    const vec2 vi = vel[i];
    const double r_i = b.radius[i];
    bdem_upper_neighbours<true>(b, p, [&](unsigned slot, unsigned j) {
        PairOutcome o;
        bdem_owned_pair(b, p, par, i, j, slot, ri, vi, r_i, pos, vel, s_in, s_out, &o);
        const unsigned twin = BDEM_PAIRS_TWIN ? b.nb_twin[slot] : 0u;
        b.pair_force[slot] = o.force;
        if (BDEM_PAIRS_TWIN) {
            b.pair_force[twin] = o.force;
        }
        if (p.rec) {
            PairGeom g;
            g.normal = o.normal;
            g.delta = o.delta;
            b.pair_geom[slot] = g;
            if (BDEM_PAIRS_TWIN) {
                b.pair_geom[twin] = g;
            }
        }
    });
}

// The gather after bdem_pairs, steps 2 to 5: the forces of i's pairs in the CPU's order,
// + those of the pairs j > i, then - those of the pairs j < i, all from i's own slots
// (BDEM_PAIRS_TWIN), or those of the pairs j < i from their canonical slots in j's lists.
extern "C" __global__ void __launch_bounds__(BDEM_STEP_BLOCK) bdem_gather(const Batch b, unsigned par) {
    const unsigned i = blockIdx.x * blockDim.x + threadIdx.x;
    BDEM_STEP_BUFFERS(b, par);
    StepParticle p;
    vec2 ri, vi;
    if (!bdem_step_start(b, i, pos, vel, pos_out, vel_out, &p, &ri, &vi)) {
        return;
    }
    const double r_i = b.radius[i];
    const vec2* __restrict__ pf = b.pair_force;
    const PairGeom* __restrict__ pg = b.pair_geom;

    vec2 f = bdem_zero();
    double c[BDEM_CONTRIB] = {0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, -BDEM_INF};
    // The stored force of a pair of i, added (j > i) or subtracted (j < i), and its record
    // terms at i's end.
    auto take = [&](unsigned at, bool upper) {
        const vec2 fo = pf[at];
        f = upper ? bdem_add(f, fo) : bdem_sub(f, fo);
        if (p.rec) {
            const PairGeom g = pg[at];
            bdem_pair_contrib(c, p.material, fo, g.normal, r_i, g.delta);
        }
    };
    bdem_upper_neighbours<false>(b, p, [&](unsigned slot, unsigned) { take(slot, true); });
    if (BDEM_PAIRS_TWIN) {
        // The forces of the pairs j < i are in i's own slots too (bdem_pairs stored them
        // in the twins).
        for (unsigned k = 0; k < p.split; ++k) {
            take(p.first + k * p.stride, false);
        }
    } else {
        bdem_lower_neighbours<false>(b, p, [&](unsigned, unsigned canon) { take(canon, false); });
    }
    bdem_step_finish(b, p, par, i, ri, vi, f, c, pos_out, vel_out);
}
