//! Tests of the plotting module: files, formats, sizes, bad inputs, ticks and clipping.

use std::fs;
use std::path::Path;

use super::axes::TickFormat;
use super::discs::DiscPainter;
use super::figure::figure_ranges;
use super::font::ensure_font;
use super::geometry::{clip_polyline, clip_segment, Rect};
use super::*;

const PNG_SIGNATURE: [u8; 8] = [0x89, b'P', b'N', b'G', 0x0d, 0x0a, 0x1a, 0x0a];

fn png_size(bytes: &[u8]) -> (u32, u32) {
    assert!(bytes.len() >= 24, "PNG too short");
    assert_eq!(&bytes[..8], &PNG_SIGNATURE, "not a PNG");
    assert_eq!(&bytes[12..16], b"IHDR");
    let w = u32::from_be_bytes([bytes[16], bytes[17], bytes[18], bytes[19]]);
    let h = u32::from_be_bytes([bytes[20], bytes[21], bytes[22], bytes[23]]);
    (w, h)
}

/// Names of all entries of a folder, sorted.
fn entries(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> =
        fs::read_dir(dir).unwrap().map(|e| e.unwrap().file_name().to_string_lossy().into_owned()).collect();
    v.sort();
    v
}

fn sample_data() -> (Vec<f64>, Vec<f64>) {
    let x: Vec<f64> = (0..=200).map(|i| f64::from(i) * 2.5e-5).collect();
    let y: Vec<f64> = x
        .iter()
        .map(|&e| {
            let peak = 2.5e-3;
            if e <= peak {
                30e9 * e * (1.0 - 0.4 * e / peak)
            } else {
                30e9 * peak * 0.6 * (-(e - peak) / 1.5e-3).exp()
            }
        })
        .collect();
    (x, y)
}

fn sample_figure<'a>(x: &'a [f64], y: &'a [f64]) -> Figure<'a> {
    let (ip, yp) = y.iter().enumerate().fold((0, f64::MIN), |acc, (i, &v)| if v > acc.1 { (i, v) } else { acc });
    Figure {
        title: "Uniaxial compression: stress-strain".to_string(),
        x_label: "axial strain (-)".to_string(),
        y_label: "axial stress (Pa)".to_string(),
        series: vec![Series { label: "simulation".to_string(), x, y, width: 2, color: (31, 119, 180) }],
        markers: vec![Marker { label: format!("peak {yp:.3e} Pa"), x: x[ip], y: yp, color: (214, 39, 40) }],
        lines: vec![Line {
            label: "E fit = 30 GPa".to_string(),
            slope: 30e9,
            intercept: 0.0,
            x0: 0.0,
            x1: 1.5e-3,
            color: (44, 160, 44),
        }],
        x_range: None,
        y_range: None,
    }
}

#[test]
fn png_has_signature_size_and_no_temp_left() {
    let dir = tempfile::tempdir().unwrap();
    let (x, y) = sample_data();
    let fig = sample_figure(&x, &y);
    let path = dir.path().join("stress_strain.png");
    render(&fig, &path, 900, 600).unwrap();
    let bytes = fs::read(&path).unwrap();
    assert!(!bytes.is_empty());
    assert_eq!(png_size(&bytes), (900, 600));
    assert_eq!(entries(dir.path()), vec!["stress_strain.png".to_string()]);
    // Overwriting an existing file works too.
    render(&fig, &path, 640, 480).unwrap();
    assert_eq!(png_size(&fs::read(&path).unwrap()), (640, 480));
    assert_eq!(entries(dir.path()), vec!["stress_strain.png".to_string()]);
    if let Ok(keep) = std::env::var("PLOT_TEST_KEEP") {
        fs::create_dir_all(&keep).unwrap();
        render(&fig, &Path::new(&keep).join("figure.png"), 1200, 800).unwrap();
    }
}

#[test]
fn svg_contains_svg_tag_and_title() {
    let dir = tempfile::tempdir().unwrap();
    let (x, y) = sample_data();
    let fig = sample_figure(&x, &y);
    let path = dir.path().join("curve.SVG");
    render(&fig, &path, 800, 500).unwrap();
    let text = fs::read_to_string(&path).unwrap();
    assert!(!text.is_empty());
    assert!(text.contains("<svg"));
    assert!(text.contains("Uniaxial compression: stress-strain"));
    assert!(text.contains("sans-serif"));
    assert_eq!(entries(dir.path()), vec!["curve.SVG".to_string()]);
}

#[test]
fn discs_png_and_svg() {
    let dir = tempfile::tempdir().unwrap();
    let mut discs = Vec::new();
    for i in 0..20 {
        for j in 0..30 {
            let r = 0.45e-3 + 0.05e-3 * f64::from((i * 7 + j * 3) % 5) / 4.0;
            discs.push(Disc {
                x: f64::from(i) * 1e-3 + if j % 2 == 0 { 0.0 } else { 0.5e-3 },
                y: f64::from(j) * 0.87e-3,
                r,
                fill: if (i + j) % 7 == 0 { (230, 160, 60) } else { (170, 190, 215) },
            });
        }
    }
    let segments = vec![
        Segment { x0: 2e-3, y0: 3e-3, x1: 3e-3, y1: 3e-3, color: (200, 0, 0), width: 3 },
        Segment { x0: 10e-3, y0: 15e-3, x1: 10.5e-3, y1: 15.87e-3, color: (200, 0, 0), width: 3 },
    ];
    let png = dir.path().join("packing.png");
    render_discs("Packing, broken bonds in red", &discs, &segments, &png, 500).unwrap();
    let bytes = fs::read(&png).unwrap();
    let (w, h) = png_size(&bytes);
    assert_eq!(w, 500);
    assert!(h > 500, "tall sample must give a tall image, got {h}");
    let svg = dir.path().join("packing.svg");
    render_discs("Packing", &discs, &segments, &svg, 500).unwrap();
    assert!(fs::read_to_string(&svg).unwrap().contains("<svg"));
    assert_eq!(entries(dir.path()), vec!["packing.png".to_string(), "packing.svg".to_string()]);
    if let Ok(keep) = std::env::var("PLOT_TEST_KEEP") {
        fs::create_dir_all(&keep).unwrap();
        render_discs("Packing, broken bonds in red", &discs, &segments, &Path::new(&keep).join("discs.png"), 600)
            .unwrap();
    }
}

#[test]
fn disc_aspect_is_equal() {
    ensure_font().unwrap();
    let discs = [Disc { x: 0.0, y: 0.0, r: 1.0, fill: (0, 0, 0) }, Disc { x: 9.0, y: 3.0, r: 1.0, fill: (0, 0, 0) }];
    for ss in [1, 2, 3] {
        let p = DiscPainter::new("t", &discs, &[], 800, ss).unwrap();
        assert_eq!(p.height % ss, 0);
        let pw = 800 * ss - p.layout.margin - p.layout.margin_right - p.layout.y_area;
        let ph = p.height - p.title_h - 2 * p.layout.margin - p.layout.x_area;
        let sx = f64::from(pw - 1) / (p.xr.1 - p.xr.0);
        let sy = f64::from(ph - 1) / (p.yr.1 - p.yr.0);
        assert!((sx / sy - 1.0).abs() < 1e-9, "sx {sx} sy {sy}");
        assert!((sx - p.px_per_unit).abs() < 1e-9 * sx);
        assert!(p.xr.0 <= -1.0 && p.xr.1 >= 10.0);
        assert!(p.yr.0 <= -1.0 && p.yr.1 >= 4.0);
    }
}

#[test]
fn empty_and_nan_inputs_do_not_panic() {
    let dir = tempfile::tempdir().unwrap();
    // Completely empty figure.
    let empty = Figure::default();
    let p = dir.path().join("empty.png");
    render(&empty, &p, 300, 200).unwrap();
    assert_eq!(png_size(&fs::read(&p).unwrap()), (300, 200));
    assert_eq!(figure_ranges(&empty), ((0.0, 1.0), (0.0, 1.0)));

    // Empty, NaN, infinite, mismatched and constant series.
    let nan = [f64::NAN; 5];
    let xs = [0.0, 1.0, f64::NAN, 3.0, f64::INFINITY, 5.0, 6.0];
    let ys = [1.0, f64::NAN, 2.0, 3.0, 4.0, -f64::INFINITY, 1e301];
    let cx = [2.0; 4];
    let cy = [7.0; 3];
    let one = [1.5];
    let fig = Figure {
        title: "NaN & <odd> \"text\"".to_string(),
        x_label: String::new(),
        y_label: "y".to_string(),
        series: vec![
            Series { label: "empty".to_string(), x: &[], y: &[], width: 0, color: (0, 0, 0) },
            Series { label: "nan".to_string(), x: &nan, y: &nan, width: 1, color: (255, 0, 0) },
            Series { label: String::new(), x: &xs, y: &ys, width: 1000, color: (0, 255, 0) },
            Series { label: "constant".to_string(), x: &cx, y: &cy, width: 2, color: (0, 0, 255) },
            Series { label: "single".to_string(), x: &one, y: &one, width: 2, color: (0, 128, 255) },
        ],
        markers: vec![Marker { label: "nan marker".to_string(), x: f64::NAN, y: 1.0, color: (1, 2, 3) }],
        lines: vec![Line {
            label: "bad line".to_string(),
            slope: f64::INFINITY,
            intercept: 0.0,
            x0: 0.0,
            x1: 1.0,
            color: (9, 9, 9),
        }],
        x_range: None,
        y_range: None,
    };
    render(&fig, &dir.path().join("nan.png"), 400, 300).unwrap();
    render(&fig, &dir.path().join("nan.svg"), 400, 300).unwrap();

    // Only NaN data: still axes 0..1.
    let only_nan = Figure {
        series: vec![Series { label: String::new(), x: &nan, y: &nan, width: 1, color: (0, 0, 0) }],
        ..Figure::default()
    };
    assert_eq!(figure_ranges(&only_nan), ((0.0, 1.0), (0.0, 1.0)));
    render(&only_nan, &dir.path().join("only_nan.png"), 200, 200).unwrap();

    // Odd fixed ranges: reversed, zero-size, NaN, tiny relative span, huge.
    for (xr, yr) in [
        (Some((1.0, 0.0)), Some((5.0, 5.0))),
        (Some((f64::NAN, 1.0)), Some((0.0, 0.0))),
        (Some((1e9, 1e9 + 1e-7)), Some((-1e300, 1e300))),
        (Some((1e-30, 2e-30)), Some((0.5, 0.5000001))),
    ] {
        let f = Figure { x_range: xr, y_range: yr, ..fig.clone() };
        render(&f, &dir.path().join("ranges.png"), 320, 240).unwrap();
    }

    // Discs: nothing, NaN, zero radius, a single point.
    let d = dir.path().join("d.png");
    render_discs("", &[], &[], &d, 300).unwrap();
    let odd = [
        Disc { x: f64::NAN, y: 0.0, r: 1.0, fill: (0, 0, 0) },
        Disc { x: 1.0, y: 1.0, r: 0.0, fill: (0, 0, 0) },
        Disc { x: 2.0, y: 1.0, r: -0.5, fill: (0, 0, 0) },
    ];
    let segs = [Segment { x0: 0.0, y0: f64::INFINITY, x1: 1.0, y1: 1.0, color: (0, 0, 0), width: 0 }];
    render_discs("odd", &odd, &segs, &d, 300).unwrap();
    render_discs("one", &odd[1..2], &[], &d, 300).unwrap();
    // A very flat and a very tall sample.
    let flat = [Disc { x: 0.0, y: 0.0, r: 0.01, fill: (0, 0, 0) }, Disc { x: 100.0, y: 0.0, r: 0.01, fill: (0, 0, 0) }];
    render_discs("flat", &flat, &[], &d, 400).unwrap();
    let tall: Vec<Disc> = flat.iter().map(|d| Disc { x: d.y, y: d.x, ..*d }).collect();
    render_discs("tall", &tall, &[], &d, 400).unwrap();
    let (w, h) = png_size(&fs::read(&d).unwrap());
    assert_eq!((w, h), (400, 1600));
}

#[test]
fn bad_requests_are_errors() {
    let dir = tempfile::tempdir().unwrap();
    let fig = Figure::default();
    assert!(matches!(render(&fig, &dir.path().join("a.jpg"), 300, 200), Err(PlotError::UnsupportedFormat(_))));
    assert!(matches!(render(&fig, &dir.path().join("noext"), 300, 200), Err(PlotError::UnsupportedFormat(_))));
    assert!(matches!(render(&fig, &dir.path().join("a.png"), 0, 200), Err(PlotError::InvalidSize { .. })));
    assert!(matches!(render(&fig, &dir.path().join("missing/a.png"), 300, 200), Err(PlotError::Io(_))));
    assert!(matches!(render_discs("", &[], &[], &dir.path().join("a.png"), 10), Err(PlotError::InvalidSize { .. })));
    let e = render(&fig, &dir.path().join("a.gif"), 300, 200).unwrap_err();
    assert!(e.to_string().contains("gif"));
    assert!(entries(dir.path()).is_empty());
}

#[test]
fn tick_labels_are_short() {
    let f = TickFormat::new((0.0, 2.0e9), 10);
    assert_eq!(f.format(1.5e9), "1.5e9");
    assert_eq!(f.format(2.0e9), "2e9");
    assert_eq!(f.format(0.0), "0");
    assert_eq!(f.format(1e-7), "0");
    let f = TickFormat::new((0.0, 1.0), 10);
    assert_eq!(f.format(0.5), "0.5");
    let f = TickFormat::new((0.0, 5e-3), 10);
    assert_eq!(f.format(2e-3), "0.002");
    let f = TickFormat::new((0.0, 5e-4), 10);
    assert_eq!(f.format(2e-4), "2e-4");
    // Labels of the actual ticks are distinct and short for many ranges.
    for r in
        [(0.0, 1.2e-4), (-3.3e9, 7.1e9), (0.0, 0.0123), (1.0e9, 1.0e9 + 3.0e3), (-1.0, 1.0), (12.0, 13.0), (0.0, 4.4e7)]
    {
        let f = TickFormat::new(r, 10);
        let labels: Vec<String> = f.ticks.iter().map(|&t| f.format(t)).collect();
        let mut unique = labels.clone();
        unique.sort();
        unique.dedup();
        assert_eq!(unique.len(), labels.len(), "{r:?}: {labels:?}");
        assert!(labels.iter().all(|l| l.len() <= 12), "{r:?}: {labels:?}");
    }
    let f = TickFormat::new((-1.0e9, 1.0e9), 10);
    assert_eq!(f.format(-5e8), "-5e8");
    let f = TickFormat::new((0.0, 250.0), 10);
    assert_eq!(f.format(150.0), "150");
}

#[test]
fn clipping() {
    let r = Rect::new((0.0, 1.0), (0.0, 1.0));
    let runs = clip_polyline([(-1.0, 0.5), (0.5, 0.5), (2.0, 0.5), (0.5, 0.25), (0.5, 0.75)].into_iter(), &r);
    assert_eq!(runs.len(), 2);
    let expect = [(0.0, 0.5), (0.5, 0.5), (1.0, 0.5)];
    assert_eq!(runs[0].len(), 3);
    for (p, q) in runs[0].iter().zip(expect) {
        assert!((p.0 - q.0).abs() < 1e-12 && (p.1 - q.1).abs() < 1e-12);
    }
    assert_eq!(runs[1].len(), 3);
    assert!(clip_segment((2.0, 2.0), (3.0, 3.0), &r).is_none());
}
