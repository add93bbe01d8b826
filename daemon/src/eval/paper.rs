//! The paper's own results (Yuguchi et al., Tables I, III and IV), printed beside ours. Copied
//! as printed, inconsistencies included (some maxima are below their means).

/// Table III: fitness mean, SD and minimum for C1–C6.
pub const TABLE3: [[f64; 3]; 6] = [
    [0.999, 0.002, 0.989],
    [0.998, 0.002, 0.990],
    [0.957, 0.043, 0.864],
    [0.560, 0.059, 0.485],
    [0.533, 0.053, 0.440],
    [0.582, 0.440, 0.480],
];

/// Table IV: orientation error (deg) per axis X, Y, Z as (mean, SD, max), for C1–C6.
pub const TABLE4: [[[f64; 3]; 3]; 6] = [
    [[0.68, 0.33, 1.40], [0.12, 0.39, 0.91], [0.07, 0.09, 0.30]],
    [[0.52, 1.70, 3.52], [4.06, 2.63, 8.01], [1.57, 0.94, 3.55]],
    [[0.29, 2.56, 5.75], [0.72, 3.36, 6.78], [0.30, 0.79, 1.92]],
    [[2.98, 2.51, 7.59], [0.80, 2.06, 5.30], [1.19, 1.29, 0.89]],
    [[1.41, 1.16, 4.34], [0.69, 1.65, 4.55], [0.33, 1.01, 1.43]],
    [[4.15, 3.71, 11.42], [1.15, 1.60, 4.29], [3.62, 3.72, 2.74]],
];

/// Section III's success rates (5 runs per pattern), as the paper states them: pitch and
/// pitch + yaw above 80 %, yaw below 20 %, at every Table I speed.
pub fn success_claim(axes: crate::camera::sim::Axes) -> &'static str {
    match axes {
        crate::camera::sim::Axes::Yaw => "< 20 %",
        _ => "> 80 %",
    }
}
