//! Workspace pictures shared by `rrs3 workspace` and the report: the polar plot of tilt
//! capacity against azimuth, tilt capacity against height, and heat maps of a map with its
//! loci and usable outline; and the report's "Workspace and singularities" section.

use std::path::{Path, PathBuf};

use super::heatmap::{HeatMap, Overlay};
use super::html::{HtmlDocument, Table};
use super::plot::{Figure, Panel, Series};
use super::{write_atomic, ReportError};
use crate::analysis::workspace_study::{WorkspaceStudy, WorkspaceStudyError};
use crate::workspace::{Loci, Outlines, TiltCapacity, VolumeStudy, WorkspaceMap};
use crate::Model;

/// The polar plot of each azimuth's first unusable tilt: (t cos a, t sin a) in degrees, with
/// the tilt capacity as a dashed circle.
#[must_use]
pub fn polar_figure(tc: &TiltCapacity) -> Figure {
    let mut pts: Vec<(f64, f64)> = tc
        .per_azimuth
        .iter()
        .map(|&(az, t)| (t.to_degrees() * az.cos(), t.to_degrees() * az.sin()))
        .collect();
    if let Some(&first) = pts.first() {
        pts.push(first);
    }
    let c = tc.capacity.to_degrees();
    let circle: Vec<(f64, f64)> = (0..=360)
        .map(|k| {
            let a = f64::from(k).to_radians();
            (c * a.cos(), c * a.sin())
        })
        .collect();
    let r = pts
        .iter()
        .fold(1.0f64, |m, p| m.max(p.0.abs()).max(p.1.abs()))
        * 1.08;
    Figure::new(&format!(
        "Largest usable tilt against azimuth at z = {:.4} m",
        tc.z
    ))
    .size(900, 820)
    .panel(
        Panel::new(
            "first unusable tilt along each azimuth",
            "tilt · cos(azimuth) (deg)",
            "tilt · sin(azimuth) (deg)",
        )
        .series_points("first unusable tilt", pts)
        .with(Series::new(&format!("tilt capacity {c:.3} deg"), circle).dashed())
        .x_range(-r, r)
        .y_range(-r, r),
    )
}

/// Tilt capacity and usable area against height.
#[must_use]
pub fn height_figure(study: &VolumeStudy) -> Figure {
    let zs = &study.heights;
    let caps: Vec<f64> = study
        .capacities
        .iter()
        .map(|c| c.capacity.to_degrees())
        .collect();
    Figure::new("Tilt capacity and usable area against height")
        .panel(
            Panel::new("Tilt capacity", "z (m)", "tilt capacity (deg)").series(
                "tilt capacity",
                zs,
                &caps,
            ),
        )
        .panel(
            Panel::new("Usable area connected to (0, 0)", "z (m)", "area (rad²)").series(
                "area",
                zs,
                &study.areas,
            ),
        )
}

fn deg_curves(curves: &[Vec<[f64; 2]>]) -> Vec<Vec<(f64, f64)>> {
    curves
        .iter()
        .map(|c| {
            c.iter()
                .map(|p| (p[0].to_degrees(), p[1].to_degrees()))
                .collect()
        })
        .collect()
}

/// A heat map of `values` (one per map cell) with the map's loci, limit boundaries and usable
/// outline drawn over it.
#[must_use]
pub fn map_heat_map(
    map: &WorkspaceMap,
    loci: &Loci,
    outlines: &Outlines,
    title: &str,
    unit: &str,
    values: Vec<f64>,
) -> HeatMap {
    let t = map.tilt_max.to_degrees();
    let limit_curves: Vec<Vec<(f64, f64)>> =
        outlines.limits.iter().flat_map(|c| deg_curves(c)).collect();
    let mut hm = HeatMap::new(
        title,
        ("ψx (deg)", "ψy (deg)", unit),
        (-t, t),
        map.n,
        values,
    )
    .overlay(Overlay {
        name: "parallel locus".into(),
        colour: (220, 30, 30),
        dashed: false,
        curves: deg_curves(&loci.parallel),
    })
    .overlay(Overlay {
        name: "serial locus".into(),
        colour: (0, 0, 0),
        dashed: false,
        curves: deg_curves(&loci.serial),
    })
    .overlay(Overlay {
        name: "usable outline".into(),
        colour: (255, 255, 255),
        dashed: false,
        curves: deg_curves(&outlines.usable),
    });
    if !limit_curves.is_empty() {
        hm = hm.overlay(Overlay {
            name: "limit boundary".into(),
            colour: (255, 140, 0),
            dashed: true,
            curves: limit_curves,
        });
    }
    hm
}

/// The report's "Workspace and singularities" section: maps at the home height (mode ooo,
/// default thresholds, T = 40°), tilt capacity against azimuth and height, heave range and
/// volume ([`WorkspaceStudy`]). A model whose home pose is not usable gets a sentence saying
/// so.
pub fn workspace_section(
    doc: &mut HtmlDocument,
    model: &Model,
    dir: &Path,
    files: &mut Vec<PathBuf>,
    headlines: &mut Vec<String>,
) -> Result<(), ReportError> {
    doc.section("Workspace and singularities");
    let study = match WorkspaceStudy::of(model) {
        Ok(study) => study,
        Err(WorkspaceStudyError::Unavailable(e)) => {
            doc.paragraph(&format!("No workspace study: {e}."));
            return Ok(());
        }
        Err(e @ WorkspaceStudyError::Failed(_)) => {
            return Err(ReportError::Analysis(e.to_string()))
        }
    };
    let WorkspaceStudy {
        home,
        map,
        loci,
        outlines,
        capacity: tc,
        volume: study,
    } = &study;
    doc.paragraph(&format!(
        "Mode ooo, home pose z = {:.4} m. A pose is usable when it is reachable, inside every joint limit, serial ≥ 0.2 and parallel ≥ 0.05. Maps over ψx, ψy ∈ [−40°, 40°] at the home height; the tilt capacity is the largest tilt reached in every direction (720 azimuths, each ray bisected to 1e-7 rad).",
        home[0]
    ));
    let ws_dir = dir.join("workspace");
    std::fs::create_dir_all(&ws_dir).map_err(|e| ReportError::Io {
        path: ws_dir.display().to_string(),
        message: e.to_string(),
    })?;
    for (stem, title, unit, values) in [
        (
            "map_parallel",
            "Parallel measure at the home height",
            "parallel",
            map.cells.iter().map(|c| c.parallel).collect::<Vec<_>>(),
        ),
        (
            "map_conditioning",
            "Conditioning of the task Jacobian at the home height",
            "1/κ(Ĵ)",
            map.cells.iter().map(|c| c.conditioning).collect(),
        ),
    ] {
        let hm = map_heat_map(map, loci, outlines, title, unit, values);
        let svg = hm.to_svg_string()?;
        let png = hm.to_png_bytes()?;
        write_atomic(&ws_dir.join(format!("{stem}.svg")), svg.as_bytes())?;
        write_atomic(&ws_dir.join(format!("{stem}.png")), &png)?;
        files.push(ws_dir.join(format!("{stem}.svg")));
        files.push(ws_dir.join(format!("{stem}.png")));
        doc.figure_png(&png, &format!("{title}: parallel loci (red), serial loci (black), usable outline (white), limit boundaries (orange)."));
    }
    let polar = polar_figure(tc);
    polar.save_both(&ws_dir.join("tilt_capacity_polar"))?;
    files.push(ws_dir.join("tilt_capacity_polar.svg"));
    doc.figure_svg(
        &polar.to_svg_string()?,
        "Tilt capacity against azimuth at the home height.",
    );
    let hf = height_figure(study);
    hf.save_both(&ws_dir.join("tilt_capacity_vs_z"))?;
    files.push(ws_dir.join("tilt_capacity_vs_z.svg"));
    doc.figure_svg(
        &hf.to_svg_string()?,
        "Tilt capacity and usable area against height (41 heights over the heave range).",
    );
    let table = Table::new(&["quantity", "value"])
        .caption("Workspace of mode ooo")
        .row(&["home height (m)".to_string(), format!("{:.6}", home[0])])
        .row(&[
            "zero-tilt heave range (m)".to_string(),
            format!("{:.7} … {:.7}", study.heave_range[0], study.heave_range[1]),
        ])
        .row(&[
            "usable area at the home height (rad²)".to_string(),
            format!("{:.6}", map.area()),
        ])
        .row(&[
            "tilt capacity at the home height (°)".to_string(),
            format!(
                "{:.4} (azimuth {:.2}°)",
                tc.capacity.to_degrees(),
                tc.azimuth.to_degrees()
            ),
        ])
        .row(&[
            "best tilt capacity (°) at z (m)".to_string(),
            format!(
                "{:.4} at {:.4}",
                study.best_capacity.to_degrees(),
                study.best_z
            ),
        ])
        .row(&[
            "usable volume (m·rad²)".to_string(),
            format!("{:.6}", study.volume),
        ])
        .row(&[
            "parallel / serial loci at the home height".to_string(),
            format!("{} / {} curve(s)", loci.parallel.len(), loci.serial.len()),
        ]);
    doc.table(&table);
    headlines.push(format!(
        "workspace: heave range {:.4} .. {:.4} m, tilt capacity {:.3} deg at the home height, volume {:.4} m rad^2",
        study.heave_range[0],
        study.heave_range[1],
        tc.capacity.to_degrees(),
        study.volume
    ));
    Ok(())
}
