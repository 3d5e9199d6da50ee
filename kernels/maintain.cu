// bdem: the per-sample work between two steps, one thread block per sample: the record
// (kernels/reduce.cuh) at record steps with the watchdog thresholds and the early stop,
// the step counter, and the neighbour-list rebuild (kernels/neighbor_list.cuh, with the
// binning of kernels/grid_sort.cuh) when some particle has moved more than skin/2 since
// the last build, the CPU's criterion (src/physics/system.rs `step`).
//
// Launched after each bdem_step with the same `par`: the next step reads buffer par ^ 1.
// A block whose sample has stopped returns at once, so a batch keeps going while some of
// its samples are done.
#include "neighbor_list.cuh"

extern "C" __global__ void __launch_bounds__(BDEM_MAINT_THREADS) bdem_maintain(const Batch b, unsigned par) {
    const unsigned s = blockIdx.x;
    SampleState* st = &b.st[s];
    const SampleParams* sp = &b.sp[s];
    __shared__ unsigned go, rebuild;
    __shared__ double sum[BDEM_RECORD_SUMS];
    const unsigned t = threadIdx.x;
    if (t == 0) {
        go = st->stop == BDEM_STOP_RUNNING;
    }
    __syncthreads();
    if (!go) {
        return;
    }
    const unsigned q = par ^ 1u;
    const unsigned long long step = st->step + 1;
    const bool at_record = step % sp->interval == 0;
    const bool at_end = step >= sp->max_steps;
    if (at_record || at_end) {
        bdem_reduce_record(b, sp, sum);
    }
    __syncthreads();
    if (t == 0) {
        if (at_record) {
            bdem_take_record(b, sp, st, sum, step);
        }
        if (st->error != BDEM_ERR_NONE) {
            st->stop = BDEM_STOP_ERROR;
        }
        if (at_end && st->stop == BDEM_STOP_RUNNING) {
            st->stop = BDEM_STOP_MAX_STEPS;
        }
        st->step = step;
        const double d2 = __longlong_as_double((long long)st->disp2_bits);
        st->disp2_bits = 0;
        rebuild = st->stop == BDEM_STOP_RUNNING && d2 > sp->half_skin2;
        if (st->stop != BDEM_STOP_RUNNING) {
            st->final_par = q;
        }
    }
    __syncthreads();
    if (rebuild) {
        bdem_rebuild(b, sp, st, q);
    }
}
