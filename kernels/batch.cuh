// bdem: shared definitions of the GPU time-step pipeline (kernels/step.cu,
// kernels/maintain.cu and the stage headers they include).
//
// A *batch* holds B independent samples, concatenated: sample s owns the particles
// [p0, p1) of every per-particle array, the neighbour slots [p0 * M, p1 * M) of every
// per-slot array (slot-major: see bdem_slot_first), its own cells, records and break events. Each sample has its own
// parameters (SampleParams), its own bookkeeping (SampleState), and takes part in nothing
// of another sample: a sample in a batch runs the same operations, in the same order, as
// the same sample alone.
//
// The layout of every struct here is mirrored by `#[repr(C)]` structs in
// src/backend/batch.rs; tests/kernel_layout.rs compares the sizes stated by the
// static_asserts at the end with the Rust side.
//
// Units: SI throughout (m, m/s, s, N, N/m, Pa), as in the Rust engine.
#pragma once
#include "law.cuh"

// Particle flag bits (Rust: backend::batch::FLAG_*).
#define BDEM_FLAG_DYNAMIC 1u  // integrated with eq. (2); else prescribed (walls)
#define BDEM_FLAG_BONDABLE 2u // a material particle (can hold bonds)
#define BDEM_FLAG_ACTIVE 4u   // takes part in the simulation
#define BDEM_FLAG_MATERIAL 8u // group Material (enters the stress and the kinetic energy)
#define BDEM_FLAG_TOP 16u     // group Top (enters the wall force)
#define BDEM_FLAG_BOTTOM 32u  // group Bottom (enters the bottom wall's force)

// No bond on this pair (Rust: neighbor::NO_BOND).
#define BDEM_NO_BOND 0xffffffffu

// SampleState::error codes (Rust: backend::batch::ERR_*).
#define BDEM_ERR_NONE 0u
#define BDEM_ERR_NEIGHBOR_CAPACITY 1u // a particle has more than M neighbours
#define BDEM_ERR_NONFINITE 2u         // a particle's position is not finite (found by the grid)
#define BDEM_ERR_RECORD_CAPACITY 3u   // more records than reserved
#define BDEM_ERR_UNSTABLE 4u          // a record failed the watchdog thresholds
#define BDEM_ERR_EVENT_CAPACITY 5u    // more break events than bonds (cannot happen)

// Values of `SampleState::stop` (why a sample stopped).
#define BDEM_STOP_RUNNING 0u
#define BDEM_STOP_EPS_MAX 1u    // eps_yy >= eps_max
#define BDEM_STOP_SOFTENED 2u   // below stop_fraction x peak for stop_window of strain
#define BDEM_STOP_MAX_STEPS 3u  // the step budget of this launch sequence is spent
#define BDEM_STOP_ERROR 4u      // see `error`

// +infinity (NVRTC has no <cmath> INFINITY).
#define BDEM_INF __longlong_as_double(0x7ff0000000000000LL)

// Number of doubles of per-particle record contributions (see step.cu).
#define BDEM_CONTRIB 8

// Parameters of one sample (Rust: backend::batch::SampleParams).
struct SampleParams {
    ContactParams law[2];     // [0] material-material, [1] material-wall
    vec2 gravity;             // g (m/s^2)
    double dt;                // tau (s)
    double half_skin2;        // (skin/2)^2 (m^2): rebuild when a particle moved farther
    double reach_skin;        // d_crit + skin (m): listed when |d| < R_i + R_j + reach_skin
    double cell_side;         // 2 R_max + reach + skin (m)
    double h0;                // inner height at eps = 0 (m)
    double wall_radius;       // r_w (m)
    double y_bottom;          // y of the bottom row's centres (m), fixed
    double width;             // inner width w (m): centres the cell grid's window
    double span;              // length the platen forces are spread over, F / (span t) (m)
    double thickness;         // out-of-plane thickness t (m)
    double eps_max;           // stop at eps_yy >= eps_max
    double stop_fraction;     // early stop below this fraction of the peak (0: never)
    double stop_window;       // ... for this much strain
    double max_overlap;       // watchdog: largest overlap allowed at a record (m)
    double max_rms;           // watchdog: largest rms speed allowed at a record (m/s)
    double local_alpha;       // alpha of Cundall's local damping (0: the viscous forms, b.damping)
    unsigned long long interval;  // steps between records
    unsigned long long max_steps; // steps of compression at most (this run)
    unsigned p0, p1;          // particle range [p0, p1)
    unsigned top;             // a top-row particle (global index)
    unsigned rec_offset, rec_capacity;  // record range
    unsigned ev_offset, ev_capacity;    // break-event range
    unsigned cell_offset, cell_capacity; // cell range (cell_capacity + 1 counters)
    unsigned stress_wall;     // 1: sigma_c and the early stop use the wall stress
    unsigned n_bonds;         // bonds formed (intact = n_bonds - broken)
    unsigned n_dynamic;       // active dynamic particles (for the rms speed)
};

// Bookkeeping of one sample, written by the kernels (Rust: backend::batch::SampleState).
struct SampleState {
    unsigned long long step;      // compression steps done
    unsigned long long disp2_bits; // max |r - r_build|^2 over the sample after the last drift, as bits
    double peak;                  // highest stress of the records so far (Pa)
    double below_since;           // strain since which the stress is below the stop level
    double y_top_pre[2];          // y of the top row before the drift of the next step, by parity
    unsigned has_below;           // below_since is set
    unsigned stop;                // BDEM_STOP_*
    unsigned error;               // BDEM_ERR_*
    unsigned final_par;           // state buffer holding the pair history at the stop
    unsigned n_records;           // records written
    unsigned n_events;            // break events written
    unsigned broken_tension;      // bonds broken in tension, in total
    unsigned broken_shear;        // bonds broken in shear, in total
    unsigned builds;              // neighbour-list builds on the device
    unsigned lost_bonds;          // intact bonds dropped by a rebuild (must stay 0)
    unsigned error_detail;        // the particle or count behind `error`
    unsigned _pad;
};

// One row of the stress-strain record (Rust: backend::batch::DeviceRecord).
struct DeviceRecord {
    double eps_yy;          // (h0 - h)/h0
    double sigma_yy;        // P&C sigma_yy of the material (Pa)
    double sigma_wall;      // top-row F_y / (w t) (Pa)
    double sigma_xx;        // P&C sigma_xx (Pa)
    double sigma_xy;        // P&C sigma_xy, symmetrised (Pa)
    double kinetic_energy;  // of the material (J)
    double rms_speed;       // of the dynamic particles (m/s)
    double max_overlap;     // largest overlap of a listed pair (m)
    double sigma_bottom;    // bottom-row -F_y / (w t) (Pa): the quasi-static indicator with sigma_wall
    unsigned long long step; // compression steps done at the record
    unsigned broken_tension, broken_shear;
};

// A bond break (Rust: backend::batch::BreakEvent).
struct BreakEvent {
    unsigned long long step; // compression step (1-based within this run) of the break
    unsigned i, j;           // the pair (global particle indices, i < j)
    unsigned bond;           // bond id in the sample's bond list
    unsigned mode;           // BDEM_BROKE_TENSION or BDEM_BROKE_SHEAR
    vec2 mid;                // midpoint of the centres (m)
    double strain;           // eps_yy before the step's drift
};

// The normal and overlap of a pair at a record step, stored by bdem_pairs in the pair's
// canonical slot for the record terms of both ends (Rust: backend::batch::PairGeom).
struct PairGeom {
    vec2 normal;  // unit normal from j to i of the canonical pair (i < j)
    double delta; // overlap R_i + R_j - |d| (m)
};

// Device pointers of the whole batch (Rust: backend::batch::BatchPointers). `pos`, `vel`
// and `state` are double-buffered: a step reads buffer `par` and writes `par ^ 1`.
struct Batch {
    const SampleParams* sp;
    SampleState* st;
    const unsigned* sample_of;   // sample of each particle
    const unsigned* flags;       // BDEM_FLAG_* of each particle
    const double* radius;        // R (m)
    const double* mass;          // m (kg)
    const double* inv_mass;      // 1/m (1/kg), 0 for walls
    const double* damping;       // c (kg/s)
    vec2* pos[2];                // r (m)
    vec2* vel[2];                // v (m/s): the half-step velocity of the next force evaluation
    vec2* ref_pos;               // r at the last build (m)
    unsigned* nb_count;          // neighbours of each particle
    unsigned* nb_split;          // how many of them have a smaller index
    unsigned* nb_j;              // neighbour indices, ascending, M slots per particle
    unsigned* nb_twin;           // the slot of the same pair in the other end's list (j < i: canonical)
    unsigned* bond_id;           // bond of the pair of a canonical slot (j > i), or BDEM_NO_BOND
    PairState* state[2];         // history of the pair of a canonical slot
    unsigned* new_count;         // rebuild scratch: the same arrays for the new list
    unsigned* new_split;
    unsigned* new_j;
    unsigned* new_bond;
    PairState* new_state;
    unsigned* cell_count;        // rebuild scratch: cell counters / starts
    unsigned* cell_members;      // rebuild scratch: particles by cell
    vec2* snap_pos;              // state at the last record (pre-drift positions)
    vec2* snap_vel;              // ... full-step velocities
    vec2* snap_acc;              // ... accelerations
    vec2* snap_force;            // ... contact + bond force of each particle
    double* contrib;             // BDEM_CONTRIB doubles per particle, written at record steps
    DeviceRecord* records;
    BreakEvent* events;
    // pair pass only: force on the lower end of the pair of a canonical slot (N), also
    // stored in its twin slot with BDEM_PAIRS_TWIN (the default)
    vec2* pair_force;
    PairGeom* pair_geom;         // pair pass only: its normal and overlap, written at record steps
    unsigned n_particles;        // particles of the whole batch
    unsigned m;                  // neighbour slots per particle
};

// The slots of particle i (of the sample owning [p0, p1)): its k-th neighbour is in slot
// bdem_slot_first(...) + k * (p1 - p0) = p0 M + k (p1 - p0) + (i - p0) (Rust:
// backend::batch::slot_index). Row k of a sample's slots holds the k-th neighbours of all
// its particles, so the threads of a warp (consecutive particles) read consecutive slots.
__device__ __forceinline__ unsigned bdem_slot_first(const SampleParams* sp, unsigned m, unsigned i) {
    return sp->p0 * m + (i - sp->p0);
}
__device__ __forceinline__ unsigned bdem_slot_stride(const SampleParams* sp) { return sp->p1 - sp->p0; }

static_assert(sizeof(SampleParams) == 304, "SampleParams layout");
static_assert(sizeof(SampleState) == 96, "SampleState layout");
static_assert(sizeof(DeviceRecord) == 88, "DeviceRecord layout");
static_assert(sizeof(BreakEvent) == 48, "BreakEvent layout");
static_assert(sizeof(PairGeom) == 24, "PairGeom layout");
static_assert(sizeof(Batch) == 296, "Batch layout");
