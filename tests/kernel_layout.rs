//! The host/device layout contract, without a GPU.
//!
//! `bdem::backend::layout` lists the size, alignment and field offsets of every struct that
//! crosses to the GPU. This test checks (1) the Rust structs against that table with
//! `size_of`/`align_of`/`offset_of!`, and (2) the table against the `static_assert` lines of
//! `kernels/law.cuh`, in both directions, and (3) the table against the layout that the
//! header's struct declarations give under the C rules. NVRTC checks the header's
//! `sizeof`/`alignof` asserts whenever a kernel is compiled (`tests/kernels_compile.rs`);
//! its offset asserts need `offsetof`, which NVRTC lacks, so nvcc checks them
//! (`scripts/gpu-check.sh`) and (3) covers them here.

use bdem::backend::cuda::LAW_HEADER;
use bdem::backend::layout::{self, StructLayout};
use bdem::backend::{KernelPairOutcome, PairInput, BROKE_NONE, BROKE_SHEAR, BROKE_TENSION};
use bdem::physics::law::{BreakMode, ContactParams, PairOutcome, PairState};
use bdem::physics::math::Vec2;
use std::collections::{BTreeMap, BTreeSet};
use std::mem::{align_of, offset_of, size_of};

macro_rules! check_rust {
    ($t:ty, $l:expr, [$($f:ident),* $(,)?]) => {{
        let l: StructLayout = $l;
        assert_eq!(size_of::<$t>(), l.size, "size_of::<{}>()", stringify!($t));
        assert_eq!(align_of::<$t>(), l.align, "align_of::<{}>()", stringify!($t));
        let rust: Vec<(&str, usize)> = vec![$((stringify!($f), offset_of!($t, $f))),*];
        assert_eq!(rust, l.fields.to_vec(), "fields of {}", stringify!($t));
    }};
}

#[test]
fn rust_structs_match_the_layout_table() {
    check_rust!(Vec2, layout::VEC2, [x, y]);
    check_rust!(ContactParams, layout::CONTACT_PARAMS, [k_r, k_a, k_t, d_crit, mu, rotation, _pad]);
    check_rust!(PairState, layout::PAIR_STATE, [xi, bonded, _pad]);
    check_rust!(PairInput, layout::PAIR_INPUT, [d, v_rel, radius_sum, tau, param, _pad]);
    check_rust!(KernelPairOutcome, layout::PAIR_OUTCOME, [force, f_n, delta, normal, broke, _pad]);
}

/// The numbers stated by the header's `static_assert` lines.
#[derive(Default, Debug)]
struct HeaderAsserts {
    size: BTreeMap<String, usize>,
    align: BTreeMap<String, usize>,
    offset: BTreeMap<(String, String), usize>,
}

fn number_after_eq(rest: &str) -> usize {
    let after = rest.split("==").nth(1).expect("`==` in static_assert");
    let digits: String = after.trim_start().chars().take_while(|c| c.is_ascii_digit()).collect();
    digits.parse().unwrap_or_else(|_| panic!("number in {rest:?}"))
}

fn parse_asserts(header: &str) -> HeaderAsserts {
    let mut a = HeaderAsserts::default();
    for line in header.lines().map(str::trim) {
        let Some(rest) = line.strip_prefix("static_assert(") else {
            continue;
        };
        let inner = |prefix: &str| rest.strip_prefix(prefix).and_then(|r| r.split(')').next()).map(str::trim);
        if let Some(name) = inner("sizeof(") {
            a.size.insert(name.to_string(), number_after_eq(rest));
        } else if let Some(name) = inner("alignof(") {
            a.align.insert(name.to_string(), number_after_eq(rest));
        } else if let Some(args) = inner("BDEM_OFFSETOF(") {
            let (s, f) = args.split_once(',').expect("BDEM_OFFSETOF(T, field)");
            a.offset.insert((s.trim().to_string(), f.trim().to_string()), number_after_eq(rest));
        } else {
            panic!("static_assert the layout test does not understand: {line}");
        }
    }
    a
}

/// The fields of each `struct NAME { ... };` in the header, in order, as (type, name).
fn parse_structs(header: &str) -> Vec<(String, Vec<(String, String)>)> {
    let mut out = Vec::new();
    let mut current: Option<(String, Vec<(String, String)>)> = None;
    for raw in header.lines() {
        let line = raw.split("//").next().unwrap().trim();
        if current.is_none() {
            if let Some(rest) = line.strip_prefix("struct ") {
                if let Some(name) = rest.strip_suffix('{') {
                    current = Some((name.trim().to_string(), Vec::new()));
                }
            }
            continue;
        }
        if line.starts_with('}') {
            out.push(current.take().unwrap());
            continue;
        }
        let (_, fields) = current.as_mut().unwrap();
        for decl in line.split(';').map(str::trim).filter(|d| !d.is_empty()) {
            // `type a, b` declares a and b of the same type.
            let mut parts = decl.split(',');
            let mut first = parts.next().unwrap().split_whitespace().collect::<Vec<_>>();
            let name = first.pop().unwrap().to_string();
            let ty = first.join(" ");
            fields.push((ty.clone(), name));
            fields.extend(parts.map(|p| (ty.clone(), p.trim().to_string())));
        }
    }
    out
}

/// (size, alignment, [(field, offset)]) of one struct, in bytes.
type CLayout = (usize, usize, Vec<(String, usize)>);

/// The C layout (size, alignment, field offsets) of the header's structs, computed from
/// their declarations with the C rules: each field at the next multiple of its alignment,
/// the size rounded up to the largest alignment.
fn c_layouts(header: &str) -> BTreeMap<String, CLayout> {
    let mut known: BTreeMap<String, CLayout> = BTreeMap::new();
    for (name, fields) in parse_structs(header) {
        let (mut off, mut align) = (0usize, 1usize);
        let mut offsets = Vec::new();
        for (ty, f) in fields {
            let (sz, al) = match ty.as_str() {
                "double" => (8, 8),
                "unsigned" | "unsigned int" | "int" => (4, 4),
                other => match known.get(other) {
                    Some(&(sz, al, _)) => (sz, al),
                    None => panic!("law.cuh: field type `{other}` of {name}.{f} unknown to the layout test"),
                },
            };
            off = off.next_multiple_of(al);
            offsets.push((f, off));
            off += sz;
            align = align.max(al);
        }
        known.insert(name, (off.next_multiple_of(align), align, offsets));
    }
    known
}

#[test]
fn header_static_asserts_state_the_same_numbers() {
    let a = parse_asserts(LAW_HEADER);
    let mut expected_offsets = BTreeSet::new();
    for l in layout::ALL {
        assert_eq!(a.size.get(l.name), Some(&l.size), "law.cuh: sizeof({})", l.name);
        assert_eq!(a.align.get(l.name), Some(&l.align), "law.cuh: alignof({})", l.name);
        for &(f, off) in l.fields {
            let key = (l.name.to_string(), f.to_string());
            assert_eq!(a.offset.get(&key), Some(&off), "law.cuh: BDEM_OFFSETOF({}, {f})", l.name);
            expected_offsets.insert(key);
        }
    }
    let names: BTreeSet<&str> = layout::ALL.iter().map(|l| l.name).collect();
    for s in a.size.keys().chain(a.align.keys()) {
        assert!(names.contains(s.as_str()), "law.cuh asserts {s}, which backend::layout does not list");
    }
    for k in a.offset.keys() {
        assert!(expected_offsets.contains(k), "law.cuh asserts offset {k:?}, which backend::layout does not list");
    }
}

/// NVRTC cannot evaluate `offsetof` (only nvcc checks those asserts), so the offsets are
/// also recomputed here from the header's declarations.
#[test]
fn header_declarations_give_the_contract_layout() {
    let structs = c_layouts(LAW_HEADER);
    assert_eq!(structs.len(), layout::ALL.len(), "structs in law.cuh: {:?}", structs.keys());
    for l in layout::ALL {
        let (size, align, fields) = structs.get(l.name).unwrap_or_else(|| panic!("struct {} not in law.cuh", l.name));
        let table: Vec<(String, usize)> = l.fields.iter().map(|&(f, o)| (f.to_string(), o)).collect();
        assert_eq!(fields, &table, "fields and offsets of {} declared in law.cuh", l.name);
        assert_eq!((*size, *align), (l.size, l.align), "size and alignment of {} declared in law.cuh", l.name);
    }
}

#[test]
fn kernel_outcome_converts_both_ways() {
    let o = PairOutcome {
        force: Vec2::new(1.0, -2.0),
        f_n: 3.0,
        delta: -4e-7,
        normal: Vec2::new(0.6, 0.8),
        broke: Some(BreakMode::Shear),
    };
    let k = KernelPairOutcome::from(o);
    assert_eq!(k.broke, BROKE_SHEAR);
    assert_eq!(k.to_outcome(), o);
    for (mode, code) in [(None, BROKE_NONE), (Some(BreakMode::Tension), BROKE_TENSION)] {
        let k = KernelPairOutcome::from(PairOutcome { broke: mode, ..o });
        assert_eq!(k.broke, code);
        assert_eq!(k.break_mode(), mode);
    }
}

/// The value of `#define NAME value` in `src`.
fn define_value(src: &str, name: &str) -> u32 {
    let key = format!("#define {name} ");
    let line = src.lines().find(|l| l.starts_with(&key)).unwrap_or_else(|| panic!("no `{key}` line"));
    line[key.len()..].split_whitespace().next().and_then(|v| v.parse().ok()).unwrap_or_else(|| panic!("{line}"))
}

/// The block sizes the host launches with are the ones the kernels are compiled for
/// (their `__launch_bounds__` and shared arrays).
#[test]
fn kernel_block_sizes_match_the_launches() {
    use bdem::backend::cuda::{REDUCE_HEADER, STEP_SOURCE};
    use bdem::backend::gpu_batch::{MAINT_BLOCK, STEP_BLOCK};
    assert_eq!(define_value(STEP_SOURCE, "BDEM_STEP_BLOCK"), STEP_BLOCK, "kernels/step.cu BDEM_STEP_BLOCK");
    assert_eq!(define_value(REDUCE_HEADER, "BDEM_MAINT_THREADS"), MAINT_BLOCK, "kernels/reduce.cuh BDEM_MAINT_THREADS");
}

/// The early stop's seating limit is the same number on both sides.
#[test]
fn seated_imbalance_matches_the_cpu() {
    use bdem::backend::cuda::REDUCE_HEADER;
    let key = "#define BDEM_SEATED_IMBALANCE ";
    let line = REDUCE_HEADER.lines().find(|l| l.starts_with(key)).expect("the define in kernels/reduce.cuh");
    let v: f64 = line[key.len()..].split_whitespace().next().unwrap().parse().unwrap();
    assert_eq!(v, bdem::physics::measure::SEATED_IMBALANCE);
}
