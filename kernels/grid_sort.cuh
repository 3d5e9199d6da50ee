// bdem: binning and counting sort of one sample's particles into square cells, by one
// thread block (the neighbour search of kernels/neighbor_list.cuh reads the result).
//
// Cells of side `cell_side` = 2 R_max + d_crit + skin cover the bounding box of the active
// particles, so every pair within the cut-off lies in the same or an adjacent cell. When
// the box needs more cells than the sample's reserve (particles thrown far out of an
// unconfined sample: under local damping nothing slows a particle in free flight), the
// cells cover a window of the reserve's size over the sample's box instead, and a
// particle outside it is binned into the window's border cell (bdem_cell_coord clamps).
// That finds the same pairs: clamping floor(t) to [0, n - 1] changes no two coordinates
// that differ by at most one into coordinates that differ by more, so a pair within one
// cell side still lies in the same or an adjacent cell. The window only costs time: the
// far particles share border cells. The order of the particles inside a cell depends on
// the atomics' order, but nothing depends on it: each particle's neighbour list is sorted
// afterwards, so the lists, and the run, do not depend on the cells' layout.
#pragma once
#include "batch.cuh"
#include "reduce.cuh"

struct BdemGrid {
    double x0, y0, side;
    unsigned nx, ny;
};

__device__ __forceinline__ unsigned bdem_cell_coord(double x, double x0, double side, unsigned n) {
    const double c = floor((x - x0) / side);
    if (!(c > 0.0)) {
        return 0;
    }
    const unsigned u = (unsigned)c;
    return u < n ? u : n - 1;
}

// The window of bdem_grid_sort when the bounding box [bx0, bx1] x [by0, by1] needs more
// cells than `cap`: at most about the reserve's height in rows (2 h0 / side + 10, what
// backend::batch::cell_capacity reserves) and as many columns as the reserve then holds,
// centred on the sample's box (x = w / 2, y = y_bottom + h0 / 2) but kept inside the
// bounding box where it fits. In doubles until the counts are small, so a box of any
// finite size is safe.
__device__ inline void bdem_grid_window(const SampleParams* sp, double bx0, double by0, double bx1, double by1,
                                        double side, BdemGrid* g) {
    const double cap = (double)sp->cell_capacity;
    const double needx = floor((bx1 - bx0) / side) + 1.0, needy = floor((by1 - by0) / side) + 1.0;
    const double ny = fmin(fmin(needy, fmax(1.0, floor(2.0 * sp->h0 / side) + 10.0)), cap);
    const double nx = fmax(1.0, fmin(needx, floor(cap / ny)));
    const double cx = 0.5 * sp->width, cy = sp->y_bottom + 0.5 * sp->h0;
    g->x0 = fmax(bx0, fmin(cx - 0.5 * nx * side, bx1 - nx * side));
    g->y0 = fmax(by0, fmin(cy - 0.5 * ny * side, by1 - ny * side));
    g->side = side;
    g->nx = (unsigned)nx;
    g->ny = (unsigned)ny;
}

// Builds the grid of the sample's active particles at positions `pos`. Returns false (on
// every thread) when a position is not finite (the bounding box is not); st->error is
// then set.
__device__ bool bdem_grid_sort(const Batch& b, const SampleParams* sp, SampleState* st, const vec2* pos,
                               BdemGrid* g) {
    __shared__ double bb[4][BDEM_MAINT_THREADS];
    __shared__ unsigned chunk_sum[BDEM_MAINT_THREADS];
    __shared__ BdemGrid sg;
    __shared__ unsigned ok;
    const unsigned t = threadIdx.x;
    double x0 = BDEM_INF, y0 = BDEM_INF, x1 = -BDEM_INF, y1 = -BDEM_INF;
    for (unsigned p = sp->p0 + t; p < sp->p1; p += BDEM_MAINT_THREADS) {
        if (b.flags[p] & BDEM_FLAG_ACTIVE) {
            x0 = fmin(x0, pos[p].x);
            y0 = fmin(y0, pos[p].y);
            x1 = fmax(x1, pos[p].x);
            y1 = fmax(y1, pos[p].y);
        }
    }
    bb[0][t] = x0;
    bb[1][t] = y0;
    bb[2][t] = x1;
    bb[3][t] = y1;
    __syncthreads();
    for (unsigned w = BDEM_MAINT_THREADS / 2; w > 0; w /= 2) {
        if (t < w) {
            bb[0][t] = fmin(bb[0][t], bb[0][t + w]);
            bb[1][t] = fmin(bb[1][t], bb[1][t + w]);
            bb[2][t] = fmax(bb[2][t], bb[2][t + w]);
            bb[3][t] = fmax(bb[3][t], bb[3][t + w]);
        }
        __syncthreads();
    }
    if (t == 0) {
        const double side = sp->cell_side;
        const double ex = (bb[2][0] - bb[0][0]) / side, ey = (bb[3][0] - bb[1][0]) / side;
        ok = isfinite(ex) && isfinite(ey) && ex >= 0.0 && ey >= 0.0;
        if (ok && (floor(ex) + 1.0) * (floor(ey) + 1.0) <= (double)sp->cell_capacity) {
            sg.x0 = bb[0][0];
            sg.y0 = bb[1][0];
            sg.side = side;
            sg.nx = (unsigned)floor(ex) + 1;
            sg.ny = (unsigned)floor(ey) + 1;
        } else if (ok) {
            bdem_grid_window(sp, bb[0][0], bb[1][0], bb[2][0], bb[3][0], side, &sg);
        }
        if (!ok) {
            st->error = BDEM_ERR_NONFINITE;
            st->stop = BDEM_STOP_ERROR;
        }
    }
    __syncthreads();
    if (!ok) {
        return false;
    }
    *g = sg;
    const unsigned ncell = sg.nx * sg.ny;
    unsigned* start = b.cell_count + 2 * (size_t)sp->cell_offset; // ncell + 1 starts
    unsigned* cursor = start + sp->cell_capacity + 1;            // ncell fill cursors
    for (unsigned c = t; c <= ncell; c += BDEM_MAINT_THREADS) {
        start[c] = 0;
    }
    __syncthreads();
    for (unsigned p = sp->p0 + t; p < sp->p1; p += BDEM_MAINT_THREADS) {
        if (b.flags[p] & BDEM_FLAG_ACTIVE) {
            const unsigned c = bdem_cell_coord(pos[p].y, sg.y0, sg.side, sg.ny) * sg.nx +
                               bdem_cell_coord(pos[p].x, sg.x0, sg.side, sg.nx);
            atomicAdd(&start[c], 1u);
        }
    }
    __syncthreads();
    // Exclusive scan of the counts: contiguous chunks per thread, then the chunk totals.
    const unsigned per = (ncell + BDEM_MAINT_THREADS - 1) / BDEM_MAINT_THREADS;
    const unsigned c0 = t * per, c1 = min(c0 + per, ncell);
    unsigned sum = 0;
    for (unsigned c = c0; c < c1; ++c) {
        sum += start[c];
    }
    chunk_sum[t] = sum;
    __syncthreads();
    if (t == 0) {
        unsigned run = 0;
        for (unsigned k = 0; k < BDEM_MAINT_THREADS; ++k) {
            const unsigned v = chunk_sum[k];
            chunk_sum[k] = run;
            run += v;
        }
        start[ncell] = run;
    }
    __syncthreads();
    unsigned run = chunk_sum[t];
    for (unsigned c = c0; c < c1; ++c) {
        const unsigned v = start[c];
        start[c] = run;
        cursor[c] = run;
        run += v;
    }
    __syncthreads();
    unsigned* members = b.cell_members + sp->p0;
    for (unsigned p = sp->p0 + t; p < sp->p1; p += BDEM_MAINT_THREADS) {
        if (b.flags[p] & BDEM_FLAG_ACTIVE) {
            const unsigned c = bdem_cell_coord(pos[p].y, sg.y0, sg.side, sg.ny) * sg.nx +
                               bdem_cell_coord(pos[p].x, sg.x0, sg.side, sg.nx);
            members[atomicAdd(&cursor[c], 1u)] = p;
        }
    }
    __syncthreads();
    return true;
}
