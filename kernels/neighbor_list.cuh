// bdem: the Verlet list of one sample rebuilt by one thread block, history carried
// (src/physics/neighbor/verlet.rs on the CPU).
//
// Each particle i gets the sorted list of every j != i with |r_i - r_j| < R_i + R_j +
// d_crit + skin (pairs of two wall particles excepted), in M fixed slots; the first
// `split` entries have j < i. The pair (i, j), i < j, keeps its history (tangential spring,
// bond flag, bond id) in i's slot of j: when it was listed before, its history moves to the
// new slot; a new pair starts from zero. A bonded pair missing from the new list would lose
// its bond: it cannot happen (a bond breaks at delta = -d_crit, inside the cut-off), and
// is counted in `lost_bonds`, as on the CPU. The result does not depend on the cell order.
#pragma once
#include "grid_sort.cuh"

#define BDEM_MAX_SLOTS 64

__device__ __forceinline__ bool bdem_is_wall(unsigned fl) {
    return !(fl & BDEM_FLAG_DYNAMIC) && !(fl & BDEM_FLAG_BONDABLE);
}

// Position of `key` in the ascending list[0], list[stride], ..., list[(n - 1) stride], or -1.
__device__ __forceinline__ int bdem_find(const unsigned* list, unsigned stride, unsigned n, unsigned key) {
    int lo = 0, hi = (int)n - 1;
    while (lo <= hi) {
        const int mid = (lo + hi) >> 1;
        const unsigned v = list[(size_t)mid * stride];
        if (v == key) {
            return mid;
        }
        if (v < key) {
            lo = mid + 1;
        } else {
            hi = mid - 1;
        }
    }
    return -1;
}

// Rebuilds the sample's list from the positions `pos`, carrying the history of state
// buffer `sbuf`. Every thread of the block calls it.
__device__ void bdem_rebuild(const Batch& b, const SampleParams* sp, SampleState* st, unsigned sbuf) {
    const vec2* pos = sbuf ? b.pos[1] : b.pos[0];
    BdemGrid g;
    if (!bdem_grid_sort(b, sp, st, pos, &g)) {
        return;
    }
    __shared__ unsigned overflow;
    __shared__ unsigned lost;
    const unsigned t = threadIdx.x;
    if (t == 0) {
        overflow = 0;
        lost = 0;
    }
    __syncthreads();
    const unsigned m = b.m;
    const unsigned* start = b.cell_count + 2 * (size_t)sp->cell_offset;
    const unsigned* members = b.cell_members + sp->p0;
    // 1. New lists, sorted by j.
    for (unsigned i = sp->p0 + t; i < sp->p1; i += BDEM_MAINT_THREADS) {
        unsigned list[BDEM_MAX_SLOTS];
        unsigned n = 0;
        const unsigned fi = b.flags[i];
        if (fi & BDEM_FLAG_ACTIVE) {
            const vec2 ri = pos[i];
            const bool wi = bdem_is_wall(fi);
            const unsigned cx = bdem_cell_coord(ri.x, g.x0, g.side, g.nx);
            const unsigned cy = bdem_cell_coord(ri.y, g.y0, g.side, g.ny);
            for (unsigned gy = cy > 0 ? cy - 1 : 0; gy <= min(cy + 1, g.ny - 1); ++gy) {
                for (unsigned gx = cx > 0 ? cx - 1 : 0; gx <= min(cx + 1, g.nx - 1); ++gx) {
                    const unsigned c = gy * g.nx + gx;
                    for (unsigned k = start[c]; k < start[c + 1]; ++k) {
                        const unsigned j = members[k];
                        if (j == i || (wi && bdem_is_wall(b.flags[j]))) {
                            continue;
                        }
                        const double cut = b.radius[i] + b.radius[j] + sp->reach_skin;
                        if (bdem_norm2(bdem_sub(pos[j], ri)) < cut * cut) {
                            if (n == m || n == BDEM_MAX_SLOTS) {
                                atomicMax(&overflow, n + 1);
                                continue;
                            }
                            unsigned z = n++;
                            while (z > 0 && list[z - 1] > j) {
                                list[z] = list[z - 1];
                                --z;
                            }
                            list[z] = j;
                        }
                    }
                }
            }
        }
        unsigned split = 0;
        while (split < n && list[split] < i) {
            ++split;
        }
        const unsigned base = bdem_slot_first(sp, m, i), stride = bdem_slot_stride(sp);
        for (unsigned k = 0; k < n; ++k) {
            b.new_j[base + k * stride] = list[k];
        }
        b.new_count[i] = n;
        b.new_split[i] = split;
    }
    __syncthreads();
    if (overflow) {
        if (t == 0) {
            st->error = BDEM_ERR_NEIGHBOR_CAPACITY;
            st->error_detail = overflow;
            st->stop = BDEM_STOP_ERROR;
        }
        return;
    }
    // 2. History of the canonical pairs (j > i) from the old list; lost bonds.
    PairState* hist = sbuf ? b.state[1] : b.state[0];
    for (unsigned i = sp->p0 + t; i < sp->p1; i += BDEM_MAINT_THREADS) {
        const size_t base = bdem_slot_first(sp, m, i); // slot k: base + k * stride
        const unsigned stride = bdem_slot_stride(sp);
        const unsigned n_new = b.new_count[i], split_new = b.new_split[i];
        const unsigned n_old = b.nb_count[i], split_old = b.nb_split[i];
        const unsigned* old_j = b.nb_j + base + (size_t)split_old * stride;
        for (unsigned k = split_new; k < n_new; ++k) {
            const size_t at = base + (size_t)k * stride;
            const int o = bdem_find(old_j, stride, n_old - split_old, b.new_j[at]);
            if (o >= 0) {
                const size_t from = base + (size_t)(split_old + o) * stride;
                b.new_state[at] = hist[from];
                b.new_bond[at] = b.bond_id[from];
            } else {
                PairState z;
                z.xi = bdem_zero();
                z.bonded = 0;
                z._pad = 0;
                b.new_state[at] = z;
                b.new_bond[at] = BDEM_NO_BOND;
            }
        }
        for (unsigned k = split_old; k < n_old; ++k) {
            const size_t at = base + (size_t)k * stride;
            if (hist[at].bonded &&
                bdem_find(b.new_j + base + (size_t)split_new * stride, stride, n_new - split_new, b.nb_j[at]) < 0) {
                atomicAdd(&lost, 1u);
            }
        }
    }
    __syncthreads();
    // 3. The new list replaces the old; the twin slots of each pair (nb_twin).
    for (unsigned i = sp->p0 + t; i < sp->p1; i += BDEM_MAINT_THREADS) {
        const size_t base = bdem_slot_first(sp, m, i);
        const unsigned stride = bdem_slot_stride(sp);
        const unsigned n = b.new_count[i], split = b.new_split[i];
        for (unsigned k = 0; k < n; ++k) {
            const size_t at = base + (size_t)k * stride;
            const unsigned j = b.new_j[at];
            b.nb_j[at] = j;
            if (k >= split) {
                hist[at] = b.new_state[at];
                b.bond_id[at] = b.new_bond[at];
            } else {
                const size_t jb = bdem_slot_first(sp, m, j);
                const unsigned js = b.new_split[j];
                const int o = bdem_find(b.new_j + jb + (size_t)js * stride, stride, b.new_count[j] - js, i);
                // o >= 0: the list is symmetric. The twins of the pair's two slots: this
                // thread writes both (the canonical slot's twin is written only here).
                const size_t canon = jb + (size_t)(js + (unsigned)o) * stride;
                b.nb_twin[at] = (unsigned)canon;
                b.nb_twin[canon] = (unsigned)at;
            }
        }
        b.nb_count[i] = n;
        b.nb_split[i] = split;
        b.ref_pos[i] = pos[i];
    }
    __syncthreads();
    if (t == 0) {
        st->builds += 1;
        st->lost_bonds += lost;
    }
}
