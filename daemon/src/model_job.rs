//! `strokerd model`: build the model once from an input and write it out for inspection.
//!
//! Input is a RealSense `.bag` (a depth frame plus its intrinsics; part labels are not recorded,
//! so the mask is the depth range and ROI alone), a PLY cloud (already deprojected, e.g. the
//! bench back), or the built-in synthetic back (depth + BodyPix-style labels). Output, in the
//! directory given: `P.ply` (points with normals), `mesh.ply`, `path.ply` (samples linked by
//! edges), `contact_poses.csv`; and a one-line summary with the time of every stage.

use crate::config::Config;
use crate::input::{
    InputError, read_bag_depth, read_ply_points, write_ply_cloud, write_ply_mesh, write_ply_path,
};
use crate::synth::{SynthBack, SynthConfig};
use rt_core::bpa::BpaReport;
use rt_core::cloud::PointCloud;
use rt_core::extract::{DepthFrame, ExtractReport, Extractor};
use rt_core::model::{Model, ModelBuilder, StrokeReport};
use rt_core::normals::NormalReport;
use rt_core::voxel::VoxelReport;
use std::fmt;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

/// Where the model comes from.
#[derive(Debug, Clone, PartialEq)]
pub enum ModelInput {
    /// A librealsense recording and the index of the depth frame to use.
    Bag {
        /// The .bag file.
        path: PathBuf,
        /// Depth frame index (0 = first).
        frame: usize,
    },
    /// A PLY point cloud (x, y, z in metres, camera frame).
    Ply {
        /// The .ply file.
        path: PathBuf,
    },
    /// The built-in synthetic back.
    Synthetic {
        /// Shape and noise seed.
        seed: u64,
    },
}

impl ModelInput {
    /// Chooses bag or PLY by the file's extension.
    pub fn from_path(path: &Path, frame: usize) -> Result<Self, ModelJobError> {
        match path.extension().and_then(|e| e.to_str()).map(str::to_ascii_lowercase).as_deref() {
            Some("bag") => Ok(Self::Bag { path: path.into(), frame }),
            Some("ply") => Ok(Self::Ply { path: path.into() }),
            _ => Err(ModelJobError::UnknownInput { path: path.display().to_string() }),
        }
    }
}

/// Why the model job failed; every message names the input or the stage.
#[derive(Debug, thiserror::Error)]
pub enum ModelJobError {
    /// The input's extension is neither .bag nor .ply.
    #[error("{path}: unknown input type (expected a .bag recording or a .ply cloud)")]
    UnknownInput {
        /// The path given.
        path: String,
    },
    /// The input file could not be read or is corrupt.
    #[error(transparent)]
    Input(InputError),
    /// A pipeline stage rejected its input.
    #[error("{stage}: {source} (input {input})")]
    Stage {
        /// The stage.
        stage: &'static str,
        /// The input, for the message.
        input: String,
        /// What the stage said.
        source: rt_core::Error,
    },
    /// Writing an output file failed.
    #[error("writing the model: {0}")]
    Output(InputError),
}

impl ModelJobError {
    /// Stable numeric code (the rt_core or input code where there is one).
    pub fn code(&self) -> u16 {
        match self {
            Self::UnknownInput { .. } => 400,
            Self::Input(e) => e.code(),
            Self::Stage { source, .. } => source.code(),
            Self::Output(e) => e.code(),
        }
    }
}

/// Wall time per stage.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct StageTimes {
    /// Reading the input file or rendering the synthetic back.
    pub input: Duration,
    /// Mask + deprojection.
    pub extract: Duration,
    /// Voxel downsampling.
    pub voxel: Duration,
    /// kd-tree + PCA normals.
    pub normals: Duration,
    /// Ball-Pivoting.
    pub mesh: Duration,
    /// Graph, ends, Dijkstra, path, contact poses.
    pub stroke: Duration,
}

impl StageTimes {
    /// The model pipeline proper (extract through stroke; input I/O excluded).
    pub fn pipeline(&self) -> Duration {
        self.extract + self.voxel + self.normals + self.mesh + self.stroke
    }
}

/// What the job did, stage by stage.
#[derive(Debug, Clone)]
pub struct ModelSummary {
    /// The input, as given.
    pub input: String,
    /// Points before downsampling.
    pub raw_points: usize,
    /// Extraction report (depth inputs only).
    pub extract: Option<ExtractReport>,
    /// Voxel stage.
    pub voxel: VoxelReport,
    /// Normal stage.
    pub normals: NormalReport,
    /// Mesh stage.
    pub mesh: BpaReport,
    /// Mesh area (m²).
    pub area_m2: f64,
    /// Path stage.
    pub stroke: StrokeReport,
    /// Timings.
    pub times: StageTimes,
}

fn ms(d: Duration) -> f64 {
    d.as_secs_f64() * 1e3
}

impl fmt::Display for ModelSummary {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let t = &self.times;
        let labels = match &self.extract {
            Some(e) if e.label_mask_applied => ", label mask",
            Some(_) => ", no labels: depth range/ROI only",
            None => "",
        };
        write!(
            f,
            "model {}: {} points{labels} -> P {} (voxels {}, truncated {}), normals ok {} flagged {}, \
             triangles {} on {} vertices (area {:.4} m2), path {:.3} m in {} samples (edges {:.3} m) | \
             ms: input {:.1} extract {:.2} voxel {:.2} normals {:.2} mesh {:.2} stroke {:.2} = {:.2}",
            self.input,
            self.raw_points,
            self.voxel.points_out,
            self.voxel.voxels,
            self.voxel.truncated,
            self.normals.ok,
            self.normals.points - self.normals.ok,
            self.mesh.triangles,
            self.mesh.vertices_used,
            self.area_m2,
            self.stroke.path.length,
            self.stroke.path.samples,
            self.stroke.dijkstra.length,
            ms(t.input),
            ms(t.extract),
            ms(t.voxel),
            ms(t.normals),
            ms(t.mesh),
            ms(t.stroke),
            ms(t.pipeline()),
        )
    }
}

/// Runs the whole model pipeline on `input` and writes the results into `out_dir`.
pub fn run_model(
    input: &ModelInput,
    cfg: &Config,
    out_dir: &Path,
) -> Result<(ModelSummary, Model), ModelJobError> {
    let name = match input {
        ModelInput::Bag { path, frame } => format!("{} (frame {frame})", path.display()),
        ModelInput::Ply { path } => path.display().to_string(),
        ModelInput::Synthetic { seed } => format!("synthetic back (seed {seed})"),
    };
    let stage = |stage: &'static str| {
        let input = name.clone();
        move |source| ModelJobError::Stage { stage, input, source }
    };
    let mut times = StageTimes::default();
    let (mut builder, mut model) = ModelBuilder::new(&cfg.model).map_err(stage("config"))?;
    let mut raw = PointCloud::with_capacity(cfg.model.max_input_points);
    let mut extract = None;

    let t = Instant::now();
    match input {
        ModelInput::Ply { path } => {
            let pts = read_ply_points(path).map_err(ModelJobError::Input)?;
            times.input = t.elapsed();
            if pts.len() > raw.capacity() {
                return Err(stage("input")(rt_core::Error::Capacity {
                    what: "input cloud points (model.max_input_points)",
                    got: pts.len(),
                    capacity: raw.capacity(),
                }));
            }
            for p in pts {
                let _ = raw.push(p);
            }
        }
        ModelInput::Bag { path, frame } => {
            let f = read_bag_depth(path, *frame).map_err(ModelJobError::Input)?;
            times.input = t.elapsed();
            let ecfg = rt_core::extract::ExtractConfig { depth_scale: f.depth_scale, ..cfg.extract };
            let t = Instant::now();
            let mut ex = Extractor::new(&f.intrinsics, &ecfg).map_err(stage("extract"))?;
            extract = Some(ex.step(&f.depth_frame(), &mut raw).map_err(stage("extract"))?);
            times.extract = t.elapsed();
        }
        ModelInput::Synthetic { seed } => {
            let f = SynthBack::new(&SynthConfig { seed: *seed, ..Default::default() }).render();
            times.input = t.elapsed();
            let ecfg = rt_core::extract::ExtractConfig { depth_scale: f.depth_scale, ..cfg.extract };
            let t = Instant::now();
            let mut ex = Extractor::new(&f.intrinsics, &ecfg).map_err(stage("extract"))?;
            let frame = DepthFrame { depth: &f.depth, labels: Some(&f.labels) };
            extract = Some(ex.step(&frame, &mut raw).map_err(stage("extract"))?);
            times.extract = t.elapsed();
        }
    }
    if raw.is_empty() {
        return Err(stage("extract")(rt_core::Error::Empty {
            what: "masked cloud (no pixel passed the mask)",
        }));
    }

    let t = Instant::now();
    let voxel = builder.voxelize(raw.points(), &mut model).map_err(stage("voxel"))?;
    times.voxel = t.elapsed();
    let t = Instant::now();
    let normals = builder.estimate_normals(&mut model).map_err(stage("normals"))?;
    times.normals = t.elapsed();
    let t = Instant::now();
    let mesh = builder.mesh(&mut model).map_err(stage("mesh"))?;
    times.mesh = t.elapsed();
    let t = Instant::now();
    let stroke = builder.stroke(&mut model).map_err(stage("stroke"))?;
    times.stroke = t.elapsed();

    write_outputs(&model, out_dir)?;
    let area_m2 = model.mesh.area(model.points.points());
    let summary = ModelSummary {
        input: name,
        raw_points: raw.len(),
        extract,
        voxel,
        normals,
        mesh,
        area_m2,
        stroke,
        times,
    };
    Ok((summary, model))
}

/// Writes P, the mesh, the path and the contact poses into `out_dir`, all or nothing: the files
/// go to a sibling staging directory first and are moved into `out_dir` only once all are written.
pub fn write_outputs(model: &Model, out_dir: &Path) -> Result<(), ModelJobError> {
    let io = |path: &Path, op: &'static str| {
        let path = path.to_path_buf();
        move |source| ModelJobError::Output(InputError::Io { path, op, source })
    };
    let name =
        out_dir.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_else(|| "model".into());
    let parent = out_dir.parent().filter(|p| !p.as_os_str().is_empty()).unwrap_or(Path::new("."));
    std::fs::create_dir_all(parent).map_err(io(parent, "create the output directory"))?;
    let stage = parent.join(format!(".{name}.partial-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&stage);
    std::fs::create_dir(&stage).map_err(io(&stage, "create the staging directory"))?;
    let written = write_files(model, &stage);
    if written.is_err() {
        let _ = std::fs::remove_dir_all(&stage);
        return written;
    }
    // Move the finished files in one by one (renames within a filesystem): nothing else in
    // `out_dir` is touched, and a reader never sees a half-written file.
    std::fs::create_dir_all(out_dir).map_err(io(out_dir, "create the output directory"))?;
    for f in OUTPUT_FILES {
        std::fs::rename(stage.join(f), out_dir.join(f)).map_err(io(&out_dir.join(f), "move into place"))?;
    }
    let _ = std::fs::remove_dir(&stage);
    Ok(())
}

/// The files a model run writes.
pub const OUTPUT_FILES: [&str; 4] = ["P.ply", "mesh.ply", "path.ply", "contact_poses.csv"];

fn write_files(model: &Model, out_dir: &Path) -> Result<(), ModelJobError> {
    let pts = model.points.points();
    write_ply_cloud(out_dir.join("P.ply"), pts, Some(&model.normals)).map_err(ModelJobError::Output)?;
    write_ply_mesh(out_dir.join("mesh.ply"), pts, Some(&model.normals), model.mesh.triangles())
        .map_err(ModelJobError::Output)?;
    let (pp, pn): (Vec<_>, Vec<_>) = model.path.iter().map(|s| (s.position, s.normal)).unzip();
    write_ply_path(out_dir.join("path.ply"), &pp, Some(&pn)).map_err(ModelJobError::Output)?;
    let mut csv =
        String::from("arc_length_m,centre_x,centre_y,centre_z,contact_x,contact_y,contact_z,qw,qx,qy,qz\n");
    for p in &model.poses {
        let q = nalgebra::UnitQuaternion::from_rotation_matrix(&p.rotation);
        csv.push_str(&format!(
            "{:.6},{:.6},{:.6},{:.6},{:.6},{:.6},{:.6},{:.6},{:.6},{:.6},{:.6}\n",
            p.arc_length,
            p.centre.x,
            p.centre.y,
            p.centre.z,
            p.contact.x,
            p.contact.y,
            p.contact.z,
            q.w,
            q.i,
            q.j,
            q.k
        ));
    }
    let path = out_dir.join("contact_poses.csv");
    let tmp = out_dir.join(".contact_poses.csv.tmp");
    std::fs::write(&tmp, csv)
        .and_then(|_| std::fs::rename(&tmp, &path))
        .map_err(|e| ModelJobError::Output(InputError::Io { path: path.clone(), op: "write", source: e }))
}
