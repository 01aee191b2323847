//! The workspace study the paper shows in its "Workspace and singularities" section: at the
//! home height of mode ooo with the default thresholds, the map over ψx, ψy ∈ [−40°, 40°]
//! with its loci and outlines, the tilt capacity against azimuth, and the 3-D study (heave
//! range, tilt capacity and usable area against height, usable volume). The report
//! (`crate::report::workspace_figures`) renders this struct.

use thiserror::Error;

use crate::state::WorkingMode;
use crate::workspace::{
    extract_loci, outline, tilt_capacity, volume_study, Evaluator, Loci, Outlines, Thresholds,
    TiltCapacity, VolumeStudy, WorkspaceError, WorkspaceMap,
};
use crate::Model;

/// Why the paper has no workspace study.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum WorkspaceStudyError {
    /// The model has no usable home pose in mode ooo (no evaluator): the report says so in a
    /// sentence and goes on.
    #[error(transparent)]
    Unavailable(WorkspaceError),
    /// A study of a usable model failed: the report stops with this error.
    #[error(transparent)]
    Failed(WorkspaceError),
}

/// The workspace of mode ooo at the paper's resolutions.
#[derive(Debug, Clone)]
pub struct WorkspaceStudy {
    /// The home pose x = (O7z, ψx, ψy) (m, rad, rad).
    pub home: [f64; 3],
    /// The map at the home height over [−T, T]², T = [`WorkspaceStudy::TILT_MAX_DEG`].
    pub map: WorkspaceMap,
    /// The singularity loci of the map.
    pub loci: Loci,
    /// The usable and limit outlines of the map.
    pub outlines: Outlines,
    /// The tilt capacity at the home height over [`WorkspaceStudy::N_AZIMUTH`] azimuths.
    pub capacity: TiltCapacity,
    /// The 3-D study over the heave range.
    pub volume: VolumeStudy,
}

impl WorkspaceStudy {
    /// The working mode of the study.
    pub const MODE: WorkingMode = WorkingMode::OOO;
    /// T: the maps span [−T, T]² in ψx, ψy (deg).
    pub const TILT_MAX_DEG: f64 = 40.0;
    /// Nodes per side of the map at the home height.
    pub const N_MAP: usize = 201;
    /// Azimuths of every tilt-capacity scan.
    pub const N_AZIMUTH: usize = 720;
    /// Heights of the 3-D study over the heave range.
    pub const N_HEIGHTS: usize = 41;
    /// Nodes per side of the maps of the 3-D study.
    pub const N_VOLUME_MAP: usize = 101;

    /// The study of `model` with the default [`Thresholds`].
    pub fn of(model: &Model) -> Result<WorkspaceStudy, WorkspaceStudyError> {
        let ev = Evaluator::new(model, Self::MODE, Thresholds::default())
            .map_err(WorkspaceStudyError::Unavailable)?;
        let failed = WorkspaceStudyError::Failed;
        let home = ev.home();
        let tilt_max = Self::TILT_MAX_DEG.to_radians();
        let map = WorkspaceMap::compute(&ev, home[0], tilt_max, Self::N_MAP).map_err(failed)?;
        let loci = extract_loci(&ev, &map);
        let outlines = outline(&ev, &map);
        let capacity = tilt_capacity(&ev, home[0], Self::N_AZIMUTH).map_err(failed)?;
        let volume = volume_study(
            &ev,
            tilt_max,
            Self::N_HEIGHTS,
            Self::N_VOLUME_MAP,
            Self::N_AZIMUTH,
        )
        .map_err(failed)?;
        Ok(WorkspaceStudy {
            home,
            map,
            loci,
            outlines,
            capacity,
            volume,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The default model's study is made of the workspace functions at the stated settings
    /// (checked here on the home pose, the map's grid and the tilt capacity); a model whose
    /// home pose is not usable has none, and says why.
    #[test]
    fn the_default_study_uses_its_settings_and_an_unusable_home_has_none() {
        let model = Model::default();
        let study = WorkspaceStudy::of(&model).unwrap();
        let ev = Evaluator::new(&model, WorkingMode::OOO, Thresholds::default()).unwrap();
        assert_eq!(study.home, ev.home());
        assert_eq!(
            (study.map.n, study.map.z, study.map.tilt_max),
            (201, ev.home()[0], 40f64.to_radians())
        );
        assert_eq!(
            study.capacity,
            tilt_capacity(&ev, ev.home()[0], 720).unwrap()
        );
        assert_eq!(study.volume.heights.len(), 41);
        assert!(study.capacity.capacity > 0.0 && study.volume.volume > 0.0);
        let [lo, hi] = study.volume.heave_range;
        assert!(lo < study.home[0] && study.home[0] < hi, "{lo} {hi}");
        // Near full stretch (l1 + l2 = 1.475 m) the legs are close to a serial singularity.
        let far = model.with_home(Some([1.47, 0.0, 0.0])).unwrap();
        assert!(matches!(
            WorkspaceStudy::of(&far),
            Err(WorkspaceStudyError::Unavailable(
                WorkspaceError::HomeNotUsable { .. }
            ))
        ));
    }
}
