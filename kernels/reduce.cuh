// bdem: the record of one sample, reduced by one thread block: the P&C stress of the
// material, the top-row force, the kinetic energy, the rms speed and the largest overlap
// (src/protocol/uniaxial.rs `Compression::record`, src/physics/system.rs `material_stress`), then
// the watchdog thresholds and the early stop of `Compression::run`.
//
// Deterministic: thread t sums the particles p0 + t, p0 + t + T, ... in that order, then a
// fixed tree adds the T partial sums. The order differs from the CPU's serial pair sum, so
// the stress agrees with the CPU's to rounding (~1e-15 relative), not bit for bit.
#pragma once
#include "batch.cuh"

// The largest platen imbalance of a record that counts toward the early stop's peak
// (src/physics/measure.rs SEATED_IMBALANCE; tests/kernel_layout.rs checks).
#define BDEM_SEATED_IMBALANCE 0.5

// Threads per block of bdem_maintain (the host emulation of tests/emu/ builds with 1).
#ifndef BDEM_MAINT_THREADS
#define BDEM_MAINT_THREADS 256
#endif

// Doubles of a sample's record sums: the BDEM_CONTRIB terms of step.cu, then the bottom
// row's force -F_y, summed here from the forces the step kept at the record (snap_force).
#define BDEM_RECORD_SUMS (BDEM_CONTRIB + 1)

// Sums (max for the last contribution term) the record terms of the sample's particles
// into out[BDEM_RECORD_SUMS] on thread 0. Every thread of the block must call it.
__device__ void bdem_reduce_record(const Batch& b, const SampleParams* sp, double* out) {
    __shared__ double red[BDEM_RECORD_SUMS][BDEM_MAINT_THREADS];
    const unsigned t = threadIdx.x;
    double acc[BDEM_RECORD_SUMS] = {0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, -BDEM_INF, 0.0};
    for (unsigned p = sp->p0 + t; p < sp->p1; p += BDEM_MAINT_THREADS) {
        const unsigned fl = b.flags[p];
        if (!(fl & BDEM_FLAG_ACTIVE)) {
            continue;
        }
        const double* c = b.contrib + (size_t)p * BDEM_CONTRIB;
        for (int k = 0; k < BDEM_CONTRIB - 1; ++k) {
            acc[k] += c[k];
        }
        acc[BDEM_CONTRIB - 1] = fmax(acc[BDEM_CONTRIB - 1], c[BDEM_CONTRIB - 1]);
        if (fl & BDEM_FLAG_BOTTOM) {
            acc[BDEM_CONTRIB] -= b.snap_force[p].y;
        }
    }
    for (int k = 0; k < BDEM_RECORD_SUMS; ++k) {
        red[k][t] = acc[k];
    }
    __syncthreads();
    for (unsigned w = BDEM_MAINT_THREADS / 2; w > 0; w /= 2) {
        if (t < w) {
            for (int k = 0; k < BDEM_RECORD_SUMS; ++k) {
                if (k == BDEM_CONTRIB - 1) {
                    red[k][t] = fmax(red[k][t], red[k][t + w]);
                } else {
                    red[k][t] += red[k][t + w];
                }
            }
        }
        __syncthreads();
    }
    if (t == 0) {
        for (int k = 0; k < BDEM_RECORD_SUMS; ++k) {
            out[k] = red[k][0];
        }
    }
}

// Thread 0: turns the sums into a record, appends it, applies the watchdog thresholds and
// the early stop (the same comparisons as the CPU loop), and sets st->stop.
__device__ void bdem_take_record(const Batch& b, const SampleParams* sp, SampleState* st, const double* sum,
                                 unsigned long long step) {
    const double rw = sp->wall_radius;
    const double h = (b.snap_pos[sp->top].y - rw) - (sp->y_bottom + rw);
    const double volume = sp->span * h * sp->thickness;
    const double inv_v = 1.0 / volume;
    DeviceRecord r;
    r.eps_yy = (sp->h0 - h) / sp->h0;
    r.sigma_xx = sum[0] * inv_v;
    r.sigma_xy = (0.5 * (sum[1] + sum[2])) * inv_v;
    r.sigma_yy = sum[3] * inv_v;
    r.sigma_wall = sum[4] / (sp->span * sp->thickness);
    r.kinetic_energy = sum[5];
    r.rms_speed = sp->n_dynamic > 0 ? sqrt(sum[6] / (double)sp->n_dynamic) : 0.0;
    r.max_overlap = sum[7];
    r.sigma_bottom = sum[BDEM_CONTRIB] / (sp->span * sp->thickness);
    r.step = step;
    r.broken_tension = st->broken_tension;
    r.broken_shear = st->broken_shear;
    if (st->n_records >= sp->rec_capacity) {
        st->error = BDEM_ERR_RECORD_CAPACITY;
        st->stop = BDEM_STOP_ERROR;
        return;
    }
    b.records[sp->rec_offset + st->n_records] = r;
    st->n_records += 1;
    if (!(isfinite(r.sigma_yy) && isfinite(r.sigma_wall) && isfinite(r.kinetic_energy) && isfinite(r.eps_yy)) ||
        r.max_overlap > sp->max_overlap || r.rms_speed > sp->max_rms) {
        st->error = BDEM_ERR_UNSTABLE;
        st->stop = BDEM_STOP_ERROR;
        return;
    }
    const double s_now = sp->stress_wall ? r.sigma_wall : r.sigma_yy;
    // The peak counts only records at which both platens carry the sample (measure::seated):
    // the top row in contact and the bottom's load within BDEM_SEATED_IMBALANCE of it.
    if (r.sigma_wall > 0.0 && fabs(r.sigma_wall - r.sigma_bottom) <= BDEM_SEATED_IMBALANCE * r.sigma_wall) {
        st->peak = fmax(st->peak, s_now);
    }
    if (r.eps_yy >= sp->eps_max) {
        st->stop = BDEM_STOP_EPS_MAX;
        return;
    }
    const double f = sp->stop_fraction;
    if (f > 0.0 && st->peak > 0.0 && s_now < f * st->peak) {
        if (!st->has_below) {
            st->has_below = 1;
            st->below_since = r.eps_yy;
        }
        if (r.eps_yy - st->below_since >= sp->stop_window) {
            st->stop = BDEM_STOP_SOFTENED;
        }
    } else {
        st->has_below = 0;
    }
}
