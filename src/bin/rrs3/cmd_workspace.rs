//! `rrs3 workspace`: maps of every pose measure at one height, or the whole 3-D workspace.

use std::fmt::Write as _;
use std::path::PathBuf;

use anyhow::{bail, Result};
use rrs3::atomic_file::OutputDir;
use rrs3::kinematics::inverse::WorkingMode;
use rrs3::report::heatmap::HeatMap;

use rrs3::workspace::map::WorkspaceMap;
use rrs3::workspace::{
    extract_loci, outline, tilt_capacity, volume_study, Evaluator, Loci, Outlines, Thresholds,
};
use rrs3::Model;
use serde_json::json;

use crate::common::{print_json, write_atomic};

/// Arguments of `rrs3 workspace`.
#[derive(clap::Args)]
#[command(after_help = "Examples:
  rrs3 workspace --z 0.9 --out ws          one height: map.csv, loci.csv, summary.json, heat maps, polar plot
  rrs3 workspace --out ws3d --json         the whole workspace: heave range, tilt capacity by height, volume

Files and --json are SI (m, rad). A pose is usable when it is reachable, inside every limit of the
model's [limits] section, serial >= --min-serial and parallel >= --min-parallel.")]
pub struct Args {
    /// One height O7z (m): the N x N map over (psi_x, psi_y). Without it: the whole 3-D workspace.
    #[arg(long, allow_hyphen_values = true)]
    pub z: Option<f64>,
    /// Working mode: three letters, 'o' elbow-out or 'i' elbow-in per leg.
    #[arg(long, default_value = "ooo")]
    pub mode: WorkingMode,
    /// Half-width T of the map square [-T, T]^2 over (psi_x, psi_y) (deg, < 90).
    #[arg(long = "tilt-max", default_value_t = 40.0, allow_hyphen_values = true)]
    pub tilt_max: f64,
    /// Nodes per side N of the map (3..=4001).
    #[arg(long, default_value_t = 201, allow_hyphen_values = true)]
    pub resolution: i64,
    /// Output directory (created if needed).
    #[arg(long, required_unless_present = "json")]
    pub out: Option<PathBuf>,
    /// Print the summary as JSON (SI) on standard output.
    #[arg(long)]
    pub json: bool,
    /// Smallest serial measure of a usable pose.
    #[arg(long = "min-serial", default_value_t = 0.2, allow_hyphen_values = true)]
    pub min_serial: f64,
    /// Smallest parallel measure of a usable pose.
    #[arg(
        long = "min-parallel",
        default_value_t = 0.05,
        allow_hyphen_values = true
    )]
    pub min_parallel: f64,
}

/// Number of azimuths of every tilt-capacity scan.
const AZIMUTHS: usize = 720;

/// The measures written to map.csv after the pose columns, and drawn as heat maps.
const MEASURES: [(&str, &str, &str); 12] = [
    ("serial", "Serial measure min |sin(phi - theta)|", "serial"),
    (
        "parallel",
        "Parallel measure 1/cond(A diag(1, 1/p, 1/p))",
        "parallel",
    ),
    (
        "conditioning",
        "Conditioning 1/cond(J diag(1, 1/p, 1/p))",
        "conditioning",
    ),
    (
        "speed_ratio_max",
        "Largest speed ratio sigma_max(J^)",
        "rad/m",
    ),
    (
        "speed_ratio_min",
        "Smallest speed ratio sigma_min(J^)",
        "rad/m",
    ),
    ("margin_theta", "Margin of the theta limit", "rad"),
    ("margin_elbow", "Margin of the elbow limit", "rad"),
    ("margin_cone", "Margin of the sphere cone limit", "rad"),
    ("tau_static_1", "Static torque tau_1", "N m"),
    ("tau_static_2", "Static torque tau_2", "N m"),
    ("tau_static_3", "Static torque tau_3", "N m"),
    ("usable", "Usable poses", "usable (1) / not (0)"),
];

fn measure_value(c: &rrs3::workspace::PoseMeasures, k: usize) -> f64 {
    match k {
        0 => c.serial,
        1 => c.parallel,
        2 => c.conditioning,
        3 => c.speed_ratio_max,
        4 => c.speed_ratio_min,
        5..=7 => c.margins[k - 5],
        8..=10 => c.tau_static[k - 8],
        _ => f64::from(u8::from(c.usable)),
    }
}

fn num(v: f64) -> String {
    if v.is_finite() {
        format!("{v}")
    } else {
        String::new()
    }
}

pub fn run(model: &Model, a: Args) -> Result<()> {
    if !(a.tilt_max.is_finite() && a.tilt_max > 0.0 && a.tilt_max < 90.0) {
        bail!("--tilt-max {}: must lie in (0, 90) degrees", a.tilt_max);
    }
    if !(3..=4001).contains(&a.resolution) {
        bail!(
            "--resolution {}: must be an integer in 3..=4001",
            a.resolution
        );
    }
    for (name, v) in [
        ("--min-serial", a.min_serial),
        ("--min-parallel", a.min_parallel),
    ] {
        if !(v.is_finite() && (0.0..=1.0).contains(&v)) {
            bail!("{name} {v}: must be a number in [0, 1]");
        }
    }
    if let Some(z) = a.z {
        if !z.is_finite() {
            bail!("--z {z}: not a finite number");
        }
    }
    let thresholds = Thresholds {
        min_serial: a.min_serial,
        min_parallel: a.min_parallel,
    };
    let ev = Evaluator::new(model, a.mode, thresholds)?;
    // The folder is written as a whole: the earlier result or the complete new one. It is
    // checked before the work, so that a folder that cannot be written is refused at once.
    let out = a.out.as_deref().map(OutputDir::begin).transpose()?;
    let tilt_max = a.tilt_max.to_radians();
    let n = a.resolution as usize;
    match a.z {
        Some(z) => one_height(&ev, z, tilt_max, n, &a, out),
        None => whole(&ev, tilt_max, n, &a, out),
    }
}

fn curves_json(curves: &[Vec<[f64; 2]>]) -> serde_json::Value {
    json!(curves)
}

/// The heat maps of a map with loci, limit boundaries and the usable outline over them.
fn heat_maps(
    ev: &Evaluator,
    map: &WorkspaceMap,
    loci: &Loci,
    outlines: &Outlines,
    only: Option<&[usize]>,
) -> Vec<(String, HeatMap)> {
    let has = ev.has_limits();
    let mut out = Vec::new();
    for (k, (key, title, unit)) in MEASURES.iter().enumerate() {
        if only.is_some_and(|o| !o.contains(&k)) {
            continue;
        }
        if (5..=7).contains(&k) && !has[k - 5] {
            continue;
        }
        let values: Vec<f64> = map.cells.iter().map(|c| measure_value(c, k)).collect();
        let title = format!("{title} at z = {:.4} m, mode {}", map.z, ev.mode());
        let hm = rrs3::report::workspace_figures::map_heat_map(
            map, loci, outlines, &title, unit, values,
        );
        out.push((format!("map_{key}"), hm));
    }
    out
}

fn map_csv(map: &WorkspaceMap) -> String {
    let mut s = String::with_capacity(map.cells.len() * 200);
    s += "psi_x,psi_y,tilt,azimuth,reachable,usable,serial,parallel,conditioning,speed_ratio_max,speed_ratio_min,margin_theta,margin_elbow,margin_cone,tau_static_1,tau_static_2,tau_static_3\n";
    for c in &map.cells {
        let _ = write!(
            s,
            "{},{},{},{},{},{}",
            c.psi_x,
            c.psi_y,
            c.tilt,
            c.azimuth,
            u8::from(c.reachable),
            u8::from(c.usable)
        );
        for k in 0..11 {
            let v = if c.reachable {
                measure_value(c, k)
            } else {
                f64::NAN
            };
            s.push(',');
            s += &num(v);
        }
        s.push('\n');
    }
    s
}

fn loci_csv(loci: &Loci) -> String {
    let mut s = String::from("kind,curve,psi_x,psi_y\n");
    for (kind, curves) in [("parallel", &loci.parallel), ("serial", &loci.serial)] {
        for (k, c) in curves.iter().enumerate() {
            for p in c {
                let _ = writeln!(s, "{kind},{k},{},{}", p[0], p[1]);
            }
        }
    }
    s
}

/// Files prepared in memory by name, written only once all of them exist.
struct Outputs(Vec<(String, Vec<u8>)>);

impl Outputs {
    fn add(&mut self, name: &str, bytes: Vec<u8>) {
        self.0.push((name.to_string(), bytes));
    }
    /// Writes every file into the folder and moves it into place ([`OutputDir`]).
    fn write(self, out: OutputDir) -> Result<()> {
        for (name, b) in self.0 {
            write_atomic(&out.path().join(name), &b)?;
        }
        out.commit()?;
        Ok(())
    }
}

fn add_heat_maps(files: &mut Outputs, maps: Vec<(String, HeatMap)>) -> Result<()> {
    for (stem, hm) in maps {
        files.add(&format!("{stem}.svg"), hm.to_svg_string()?.into_bytes());
        files.add(&format!("{stem}.png"), hm.to_png_bytes()?);
    }
    Ok(())
}

fn one_height(
    ev: &Evaluator,
    z: f64,
    tilt_max: f64,
    n: usize,
    a: &Args,
    out: Option<OutputDir>,
) -> Result<()> {
    let map = WorkspaceMap::compute(ev, z, tilt_max, n)?;
    let loci = extract_loci(ev, &map);
    let outlines = outline(ev, &map);
    let area = map.area();
    let tc = tilt_capacity(ev, z, AZIMUTHS)?;
    let summary = json!({
        "z": z,
        "mode": ev.mode().to_string(),
        "area_rad2": area,
        "tilt_capacity_rad": tc.capacity,
        "tilt_capacity_azimuth_rad": tc.azimuth,
        "loci": {"parallel": curves_json(&loci.parallel), "serial": curves_json(&loci.serial)},
        "resolution": n,
        "tilt_max_rad": tilt_max,
        "home": ev.home(),
        "min_serial": ev.thresholds().min_serial,
        "min_parallel": ev.thresholds().min_parallel,
    });
    if let Some(out) = out {
        let mut files = Outputs(Vec::new());
        files.add("map.csv", map_csv(&map).into_bytes());
        files.add("loci.csv", loci_csv(&loci).into_bytes());
        files.add(
            "summary.json",
            (serde_json::to_string_pretty(&summary)? + "\n").into_bytes(),
        );
        add_heat_maps(&mut files, heat_maps(ev, &map, &loci, &outlines, None))?;
        let polar = rrs3::report::workspace_figures::polar_figure(&tc);
        files.add(
            "tilt_capacity_polar.svg",
            polar.to_svg_string()?.into_bytes(),
        );
        files.add("tilt_capacity_polar.png", polar.to_png_bytes()?);
        files.write(out)?;
    }
    if a.json {
        return print_json(&summary);
    }
    println!(
        "workspace at z = {z} m, mode {}, {n}x{n} map over psi_x, psi_y in [-{}, {}] deg",
        ev.mode(),
        a.tilt_max,
        a.tilt_max
    );
    println!("usable area connected to (0, 0): {area:.6} rad^2");
    let level = ev.measure(z, 0.0, 0.0);
    if !level.usable {
        // Nothing is connected to a level pose that is itself not usable: say why.
        println!(
            "the level pose (0, 0) is not usable at this height: {}",
            ev.why_not_usable(&level)
        );
    }
    println!(
        "tilt capacity: {:.4} deg (worst azimuth {:.4} deg)",
        tc.capacity.to_degrees(),
        tc.azimuth.to_degrees()
    );
    println!(
        "loci: {} parallel curve(s), {} serial curve(s)",
        loci.parallel.len(),
        loci.serial.len()
    );
    if let Some(dir) = &a.out {
        println!("wrote {}", dir.display());
    }
    Ok(())
}

fn whole(ev: &Evaluator, tilt_max: f64, n: usize, a: &Args, out: Option<OutputDir>) -> Result<()> {
    let study = volume_study(ev, tilt_max, 41, 101, AZIMUTHS)?;
    let by_z: Vec<[f64; 2]> = study.capacities.iter().map(|c| [c.z, c.capacity]).collect();
    let summary = json!({
        "mode": ev.mode().to_string(),
        "heave_range_m": study.heave_range,
        "volume_m_rad2": study.volume,
        "tilt_capacity_by_z": by_z,
        "best_z_m": study.best_z,
        "best_tilt_capacity_rad": study.best_capacity,
        "area_by_z": study.heights.iter().zip(&study.areas).map(|(z, a)| [*z, *a]).collect::<Vec<_>>(),
        "tilt_max_rad": tilt_max,
        "home": ev.home(),
        "min_serial": ev.thresholds().min_serial,
        "min_parallel": ev.thresholds().min_parallel,
    });
    if let Some(out) = out {
        let mut files = Outputs(Vec::new());
        files.add(
            "summary.json",
            (serde_json::to_string_pretty(&summary)? + "\n").into_bytes(),
        );
        let mut csv = String::from("z,area_rad2,tilt_capacity_rad,tilt_capacity_azimuth_rad\n");
        for (c, area) in study.capacities.iter().zip(&study.areas) {
            let _ = writeln!(csv, "{},{},{},{}", c.z, area, c.capacity, c.azimuth);
        }
        files.add("heights.csv", csv.into_bytes());
        let fig = rrs3::report::workspace_figures::height_figure(&study);
        files.add("tilt_capacity_vs_z.svg", fig.to_svg_string()?.into_bytes());
        files.add("tilt_capacity_vs_z.png", fig.to_png_bytes()?);
        // Slices at five heights across the heave range.
        let [lo, hi] = study.heave_range;
        let mut map = WorkspaceMap::compute(ev, lo, tilt_max, n)?;
        for k in 0..5 {
            let z = lo + (hi - lo) * (0.1 + 0.2 * k as f64);
            map.recompute(ev, z);
            let loci = extract_loci(ev, &map);
            let outlines = outline(ev, &map);
            let maps = heat_maps(ev, &map, &loci, &outlines, Some(&[1, 11]));
            let named = maps
                .into_iter()
                .map(|(stem, hm)| (format!("slice_{k}_{}", stem.trim_start_matches("map_")), hm))
                .collect();
            add_heat_maps(&mut files, named)?;
        }
        files.write(out)?;
    }
    if a.json {
        return print_json(&summary);
    }
    println!("workspace of mode {}", ev.mode());
    println!(
        "zero-tilt heave range: {:.7} .. {:.7} m",
        study.heave_range[0], study.heave_range[1]
    );
    println!("usable volume: {:.6} m rad^2", study.volume);
    println!(
        "best tilt capacity: {:.4} deg at z = {:.4} m",
        study.best_capacity.to_degrees(),
        study.best_z
    );
    if let Some(dir) = &a.out {
        println!("wrote {}", dir.display());
    }
    Ok(())
}
