//! Charts written to a temporary directory and read back with the `png` crate; error cases.
//! With `PLOT_SAMPLES_DIR` set, `samples_for_a_person` also writes sample charts there.

use super::*;
use std::path::PathBuf;

const RED: [u8; 3] = [220, 40, 40];
const BLUE: [u8; 3] = [30, 90, 200];

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("strokerd-plot-{}", std::process::id()));
    std::fs::create_dir_all(&d).expect("temp dir");
    d.join(name)
}

/// (width, height, RGB bytes) of a PNG.
fn read_png(p: &Path) -> (u32, u32, Vec<u8>) {
    let f = std::io::BufReader::new(std::fs::File::open(p).expect("open png"));
    let mut r = png::Decoder::new(f).read_info().expect("png header");
    let mut buf = vec![0; r.output_buffer_size().expect("buffer size")];
    let info = r.next_frame(&mut buf).expect("png data");
    assert_eq!(info.color_type, png::ColorType::Rgb);
    buf.truncate(info.buffer_size());
    (info.width, info.height, buf)
}

fn count_colour(rgb: &[u8], c: [u8; 3]) -> usize {
    rgb.chunks_exact(3).filter(|p| *p == c).count()
}

fn sine(n: usize, phase: f64) -> Vec<(f64, f64)> {
    (0..n).map(|i| i as f64 * 0.1).map(|t| (t, 0.5 + 0.4 * (t + phase).sin())).collect()
}

#[test]
fn line_chart_has_its_size_and_series_colours() {
    let (a, mut b) = (sine(100, 0.0), sine(100, 1.5));
    b[40].1 = f64::NAN;
    b[41].0 = f64::INFINITY;
    let series =
        [Series { label: "C1", points: &a, color: RED }, Series { label: "C2", points: &b, color: BLUE }];
    let chart = LineChart {
        title: "fitness",
        x_label: "time [s]",
        y_label: "fitness",
        y_range: None,
        series: &series,
        hlines: &[(0.4, "gate 0.4")],
    };
    let p = tmp("line.png");
    line_chart_png(&p, 640, 400, &chart).expect("line chart");
    let (w, h, rgb) = read_png(&p);
    assert_eq!((w, h), (640, 400));
    assert!(count_colour(&rgb, RED) > 200, "red series visible");
    assert!(count_colour(&rgb, BLUE) > 200, "blue series visible");
}

#[test]
fn panels_tile_the_charts() {
    let a = sine(50, 0.0);
    let series = [Series { label: "x", points: &a, color: RED }];
    let one = LineChart {
        title: "C",
        x_label: "t",
        y_label: "y",
        y_range: Some((0.0, 1.0)),
        series: &series,
        hlines: &[],
    };
    let p = tmp("panels.png");
    panels_png(&p, 300, 200, 2, &[one, one, one]).expect("panels");
    let (w, h, rgb) = read_png(&p);
    assert_eq!((w, h), (600, 400));
    // Every panel drew its series: red in each of the three occupied quadrants.
    let red_in = |x0: usize, y0: usize| {
        (y0..y0 + 200).any(|y| (x0..x0 + 300).any(|x| rgb[(y * 600 + x) * 3..][..3] == RED))
    };
    assert!(red_in(0, 0) && red_in(300, 0) && red_in(0, 200));
    assert!(!red_in(300, 200));
    assert_eq!(panels_png(&p, 300, 200, 4, &[one]).map(|_| read_png(&p).0).ok(), Some(300));
}

#[test]
fn grid_has_cell_colours_and_grey_for_no_data() {
    let text: Vec<String> = ["5/5", "0/5", "-", "3/5"].iter().map(|s| s.to_string()).collect();
    let chart = GridChart {
        title: "success",
        row_labels: &["wave", "bow"],
        col_labels: &["slow", "fast"],
        values: &[1.0, 0.0, f64::NAN, 0.6],
        cell_text: &text,
    };
    let p = tmp("grid.png");
    grid_png(&p, 90, 40, &chart).expect("grid");
    let (w, h, rgb) = read_png(&p);
    assert!(w >= 2 * 90 && h >= 2 * 40);
    for c in [grid::value_color(1.0), grid::value_color(0.0), grid::value_color(f64::NAN)] {
        assert!(count_colour(&rgb, c) > 500, "cell colour {c:?} present");
    }
}

#[test]
fn bad_input_is_an_error_with_a_code() {
    let p = tmp("bad.png");
    let grid =
        GridChart { title: "g", row_labels: &["a"], col_labels: &["x", "y"], values: &[0.5], cell_text: &[] };
    let e = grid_png(&p, 50, 30, &grid).expect_err("values length");
    assert_eq!(e.code(), 1304);
    assert!(e.to_string().contains("1 values for 1 rows x 2 columns"), "{e}");
    let text = vec!["a".to_string()];
    let grid = GridChart { values: &[0.5, 0.5], cell_text: &text, ..grid };
    assert_eq!(grid_png(&p, 50, 30, &grid).map_err(|e| e.code()).err(), Some(1304));
    let empty = GridChart { row_labels: &[], values: &[], cell_text: &[], ..grid };
    assert_eq!(grid_png(&p, 50, 30, &empty).map_err(|e| e.code()).err(), Some(1303));
    let ok = GridChart { values: &[0.5, 0.5], cell_text: &[], ..grid };
    assert_eq!(grid_png(&p, 0, 30, &ok).map_err(|e| e.code()).err(), Some(1302));
    assert_eq!(grid_png(&p, u32::MAX, 30, &ok).map_err(|e| e.code()).err(), Some(1302));

    let chart = LineChart { title: "t", x_label: "", y_label: "", y_range: None, series: &[], hlines: &[] };
    for (w, h) in [(0, 100), (100, 0), (9000, 100), (60, 60)] {
        let e = line_chart_png(&p, w, h, &chart).expect_err("size");
        assert_eq!(e.code(), 1302, "{w}x{h}: {e}");
    }
    let bad_range = LineChart { y_range: Some((1.0, 1.0)), ..chart };
    assert_eq!(line_chart_png(&p, 400, 300, &bad_range).map_err(|e| e.code()).err(), Some(1305));
    let nan_range = LineChart { y_range: Some((f64::NAN, 1.0)), ..chart };
    assert_eq!(line_chart_png(&p, 400, 300, &nan_range).map_err(|e| e.code()).err(), Some(1305));
    assert_eq!(panels_png(&p, 400, 300, 2, &[]).map_err(|e| e.code()).err(), Some(1303));
    assert_eq!(panels_png(&p, 400, 300, 0, &[chart]).map_err(|e| e.code()).err(), Some(1302));
    assert_eq!(panels_png(&p, 4000, 300, 3, &[chart; 3]).map_err(|e| e.code()).err(), Some(1302));
    let missing = Path::new("/nonexistent-dir/x.png");
    assert_eq!(line_chart_png(missing, 400, 300, &chart).map_err(|e| e.code()).err(), Some(1300));
}

#[test]
fn degenerate_data_draws_without_panicking() {
    let p = tmp("degenerate.png");
    let nan = [(f64::NAN, f64::NAN), (1.0, f64::INFINITY), (f64::NEG_INFINITY, 2.0)];
    let flat = [(0.0, 3.0), (0.0, 3.0)];
    let lone = [(1.0, 1.0), (f64::NAN, 0.0), (2.0, 5.0), (3.0, 1e300), (4.0, -1e300)];
    let series = [
        Series { label: "nan", points: &nan, color: RED },
        Series { label: "", points: &flat, color: BLUE },
        Series { label: "lone", points: &lone, color: [0, 150, 0] },
    ];
    let none = LineChart { title: "", x_label: "", y_label: "", y_range: None, series: &[], hlines: &[] };
    line_chart_png(&p, 300, 200, &none).expect("no series");
    let all_nan = LineChart { series: &series[..1], hlines: &[(f64::NAN, "x")], ..none };
    line_chart_png(&p, 300, 200, &all_nan).expect("all-NaN series");
    let flat_only = LineChart { series: &series[1..2], ..none };
    line_chart_png(&p, 300, 200, &flat_only).expect("one x value");
    let mixed =
        LineChart { series: &series, y_range: Some((0.0, 10.0)), hlines: &[(20.0, "off scale")], ..none };
    line_chart_png(&p, 300, 200, &mixed).expect("points off the fixed range");
    let (_, _, rgb) = read_png(&p);
    assert!(count_colour(&rgb, [0, 150, 0]) > 0, "lone point drawn as a dot");
    let huge = LineChart { series: &series[2..], ..none };
    line_chart_png(&p, 300, 200, &huge).expect("huge values autoscaled");
    let long = "a very long title that does not fit into the small chart at all, not even nearly";
    let tiny = LineChart { title: long, x_label: long, y_label: long, ..mixed };
    line_chart_png(&p, 200, 150, &tiny).expect("long labels are cut");
}

#[test]
fn samples_for_a_person() {
    let Some(dir) = std::env::var_os("PLOT_SAMPLES_DIR").map(PathBuf::from) else {
        return;
    };
    std::fs::create_dir_all(&dir).expect("samples dir");
    let colours =
        [[31, 119, 180], [255, 127, 14], [44, 160, 44], [214, 39, 40], [148, 103, 189], [140, 86, 75]];
    let curves: Vec<Vec<(f64, f64)>> = (0..3)
        .map(|k| {
            (0..300)
                .map(|i| {
                    let t = i as f64 * 0.05;
                    let drop = if k == 2 && (8.0..9.0).contains(&t) { 0.45 } else { 0.0 };
                    let y = 0.85 - 0.05 * k as f64 + 0.06 * (t * (1.0 + k as f64 * 0.4)).sin() - drop;
                    (t, if k == 1 && (5.0..5.5).contains(&t) { f64::NAN } else { y })
                })
                .collect()
        })
        .collect();
    let names = ["breathing", "bowing", "twisting"];
    let series: Vec<Series> =
        (0..3).map(|k| Series { label: names[k], points: &curves[k], color: colours[k] }).collect();
    let chart = LineChart {
        title: "ICP fitness during the stroke",
        x_label: "time since start of stroke [s]",
        y_label: "fitness",
        y_range: Some((0.0, 1.0)),
        series: &series,
        hlines: &[(0.4, "gate 0.4")],
    };
    line_chart_png(&dir.join("line.png"), 800, 450, &chart).expect("sample line chart");
    let titles = ["C1", "C2", "C3", "C4", "C5", "C6"];
    let panels: Vec<LineChart> = titles
        .iter()
        .enumerate()
        .map(|(i, t)| LineChart { title: t, series: &series[i % 3..i % 3 + 1], y_range: None, ..chart })
        .collect();
    panels_png(&dir.join("panels.png"), 420, 280, 3, &panels).expect("sample panels");
    let rows = ["breathing", "bowing", "twisting", "leaning"];
    let cols = ["slow/soft", "slow/firm", "fast/soft", "fast/firm"];
    let values: Vec<f64> = (0..16).map(|i| if i == 13 { f64::NAN } else { (i % 6) as f64 / 5.0 }).collect();
    let text: Vec<String> = values
        .iter()
        .map(|v| if v.is_nan() { "-".into() } else { format!("{}/5", (v * 5.0).round()) })
        .collect();
    let grid = GridChart {
        title: "Stroke success by pattern and mode",
        row_labels: &rows,
        col_labels: &cols,
        values: &values,
        cell_text: &text,
    };
    grid_png(&dir.join("grid.png"), 110, 44, &grid).expect("sample grid");
}
