// bdem: evaluates N independent pairs with the law of law.cuh, one thread per pair.
//
// Used by the parity test (tests/gpu_parity.rs) through backend::cuda::eval_pairs_gpu: the
// same inputs and states go through the Rust `evaluate_pair` and through this kernel, and
// the outcomes and updated states must agree bit for bit.
//
// Compiled by NVRTC (src/backend/cuda.rs, which hands it law.cuh as a header) with
// --fmad=false; it also compiles with nvcc -I kernels.
#include "law.cuh"

// params:   table of n_params parameter sets (read only)
// inputs:   n pair inputs; inputs[i].param indexes params (checked on the host)
// states:   n pair states, updated in place
// outcomes: n outcomes, written
extern "C" __global__ void law_eval_f64(const ContactParams* __restrict__ params, unsigned n_params,
                                        const PairInput* __restrict__ inputs,
                                        PairState* __restrict__ states,
                                        PairOutcome* __restrict__ outcomes, unsigned n) {
    const unsigned i = blockIdx.x * blockDim.x + threadIdx.x;
    if (i >= n) {
        return;
    }
    const PairInput in = inputs[i];
    if (in.param >= n_params) {
        return; // the host rejects such inputs before launching; never read out of bounds
    }
    PairState st = states[i];
    PairOutcome out;
    bdem_evaluate_pair(&params[in.param], in.d, in.radius_sum, in.v_rel, in.tau, &st, &out);
    states[i] = st;
    outcomes[i] = out;
}
