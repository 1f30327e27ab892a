//! Building the solution atlas of `ghv_core::ocp::atlas` (`ghv atlas build`), re-deriving its
//! entries from their parents (the test that the shipped data is what the build produces),
//! and the seeded draws over the envelope of issue 11 that both the build and the envelope
//! test use (with different seeds).
//!
//! The build is deterministic and single-threaded: for each of [`ATLAS_BUILD_DRAWS`] draws
//! (seed [`ATLAS_BUILD_SEED`]) in the atlas frame it continues from the nearest stored
//! solution (an entry or the stored seed); a draw reached within [`EASY_ITERATIONS`] Newton
//! iterations is covered and adds nothing; one that took more becomes an entry (its parent
//! the one it was reached from); one that failed is reached through the midpoint (bisection,
//! [`BISECTION_DEPTH`] levels), every point reached becoming an entry. A draw that cannot be
//! reached that way is left out (logged).

use crate::campaign::SplitMix64;
use crate::models::ModelSet;
use crate::plan::{scenario_params, PlanError};
use crate::Scenario;
use ghv_core::ocp::atlas::{
    build_continuation_settings, continue_from_entry, nearest_entries, AtlasEntry, AtlasMap,
    AtlasReach, ATLAS_INTERVALS, ATLAS_WEIGHT_LB,
};
use ghv_core::ocp::{AscentWorkspace, ColdProblem, ColdStage, NoLog, Params, NY};
use ghv_core::units::Scales;

/// Seed of the build's draws (the envelope test draws with its own).
pub const ATLAS_BUILD_SEED: u64 = 0xA71A5;
/// Draws of the build.
pub const ATLAS_BUILD_DRAWS: usize = 60;
/// A draw reached within this many Newton iterations is covered (no entry added).
pub const EASY_ITERATIONS: usize = 40;
/// Newton-iteration cap of one continuation of the build (and of its re-derivation).
pub const BUILD_ITERATIONS: usize = 200;
/// Levels of bisection towards a draw that a straight continuation does not reach.
pub const BISECTION_DEPTH: usize = 2;

/// `n` scenarios over the envelope of issue 11: latitude -40..55 deg, any longitude,
/// inclination |lat| + 2 .. min(|lat| + 50, 100) deg, initial 60,000-100,000 ft, 5,000-6,500
/// ft/s inertial, 250,000-300,000 lb, flight path 0; targets 120,000-200,000 ft, 12,000-17,000
/// ft/s, flight path 0; alpha_max 7.5-10 deg on every fourth (k = 3, 7, ...: a quarter
/// exactly). The launch heading is the ascending azimuth.
pub fn envelope_scenarios(seed: u64, n: usize) -> Vec<Scenario> {
    let mut g = SplitMix64::new(seed);
    (0..n)
        .map(|k| {
            let mut sc = Scenario::nominal();
            let lat = g.range(-40.0, 55.0);
            let lon = g.range(-180.0, 180.0);
            let inc = g.range(lat.abs() + 2.0, (lat.abs() + 50.0).min(100.0));
            sc.initial.latitude_deg = lat;
            sc.initial.longitude_deg = lon;
            sc.initial.altitude_ft = g.range(60_000.0, 100_000.0);
            sc.initial.speed_ft_s = g.range(5_000.0, 6_500.0);
            sc.initial.weight_lb = g.range(250_000.0, 300_000.0);
            sc.initial.flight_path_deg = 0.0;
            sc.target.altitude_ft = g.range(120_000.0, 200_000.0);
            sc.target.speed_ft_s = g.range(12_000.0, 17_000.0);
            sc.target.inclination_deg = inc;
            sc.target.flight_path_deg = 0.0;
            let amax = g.range(7.5, 10.0);
            sc.constraints.alpha_max_deg = (k % 4 == 3).then_some(amax);
            sc.name = Some(format!("envelope #{k}"));
            sc
        })
        .collect()
}

/// A scenario's parameters in the atlas frame (`None`: the atlas does not apply to it).
pub fn atlas_params(sc: &Scenario) -> Result<Option<Params>, PlanError> {
    let (p, scales) = scenario_params(sc)?;
    Ok(AtlasMap::of(&p, scales).map(|m| m.apply(&p)))
}

/// An entry being built (owned data; [`BuiltEntry::view`] is the stored form).
#[derive(Debug, Clone)]
pub struct BuiltEntry {
    /// Parameters (atlas frame).
    pub params: Params,
    /// Parent entry (`None`: the stored seed).
    pub parent: Option<u16>,
    /// Node vectors, f32.
    pub nodes: Vec<[f32; NY]>,
    /// Controls (alpha, roll), f32.
    pub controls: Vec<[f32; 2]>,
}

impl BuiltEntry {
    /// The entry as the atlas stores it.
    pub fn view(&self) -> AtlasEntry<'_> {
        AtlasEntry {
            params: self.params,
            parent: self.parent,
            reach: AtlasReach::Straight,
            nodes: &self.nodes,
            controls: &self.controls,
        }
    }
}

/// The build's context: the nominal models (no wind), the atlas's scales, one workspace.
struct Builder {
    set: ModelSet,
    ws: Box<AscentWorkspace<{ crate::CAP }>>,
}

impl Builder {
    fn new() -> Self {
        Self {
            set: ModelSet::default(),
            ws: AscentWorkspace::new_boxed(),
        }
    }

    /// Straight continuation from `from` (an entry of `entries`, or the stored seed) to `to`
    /// on [`ATLAS_INTERVALS`] intervals: (converged, Newton iterations).
    fn reach(
        &mut self,
        entries: &[BuiltEntry],
        from: Option<usize>,
        to: &Params,
    ) -> Result<(bool, usize), PlanError> {
        let mut pb = build_problem(self.set.models(), to);
        let view = from.map(|k| entries[k].view());
        let from_params = view
            .as_ref()
            .map_or_else(ghv_core::ocp::seed::seed_params, |e| e.params);
        let att = continue_from_entry(
            &mut self.ws,
            &mut pb,
            view.as_ref(),
            &from_params,
            ColdStage::FromAtlas(from.unwrap_or(usize::MAX)),
            BUILD_ITERATIONS,
        )?;
        Ok((att.converged, att.newton_iterations))
    }

    /// The workspace's solution as an entry.
    fn entry(&self, params: Params, parent: Option<usize>) -> BuiltEntry {
        let m = self.ws.m;
        BuiltEntry {
            params,
            parent: parent.map(|k| k as u16),
            nodes: self.ws.nodes[..=m]
                .iter()
                .map(|n| core::array::from_fn(|i| n[i] as f32))
                .collect(),
            controls: self.ws.controls[..=m]
                .iter()
                .map(|c| [c.alpha as f32, c.roll as f32])
                .collect(),
        }
    }

    /// Reaches `to` from `from`, through midpoints when the straight path fails; every point
    /// reached is added. The index of `to`'s entry, or `None`.
    fn grow(
        &mut self,
        entries: &mut Vec<BuiltEntry>,
        from: Option<usize>,
        to: &Params,
        depth: usize,
        log: &mut dyn FnMut(&str),
    ) -> Result<Option<usize>, PlanError> {
        let (ok, its) = self.reach(entries, from, to)?;
        if ok {
            entries.push(self.entry(*to, from));
            log(&format!(
                "  entry {} from {} ({its} iterations)",
                entries.len() - 1,
                name(from)
            ));
            return Ok(Some(entries.len() - 1));
        }
        if depth == 0 {
            return Ok(None);
        }
        let start = from.map_or_else(ghv_core::ocp::seed::seed_params, |k| entries[k].params);
        let mid = Params::blend(&start, to, 0.5);
        let Some(k) = self.grow(entries, from, &mid, depth - 1, log)? else {
            return Ok(None);
        };
        self.grow(entries, Some(k), to, depth - 1, log)
    }
}

fn name(k: Option<usize>) -> String {
    k.map_or("the stored seed".into(), |k| format!("atlas:{k}"))
}

/// Builds the atlas (see the module's text) from `draws` draws of seed `seed`; `log` gets a
/// line per draw.
pub fn build_atlas(
    seed: u64,
    draws: usize,
    log: &mut dyn FnMut(&str),
) -> Result<Vec<BuiltEntry>, PlanError> {
    let mut b = Builder::new();
    let mut entries: Vec<BuiltEntry> = Vec::new();
    for (i, sc) in envelope_scenarios(seed, draws).iter().enumerate() {
        let Some(p) = atlas_params(sc)? else {
            continue;
        };
        let views: Vec<AtlasEntry<'_>> = entries.iter().map(BuiltEntry::view).collect();
        let (near, _) = nearest_entries::<1>(&views, &p);
        let from = near[0].0;
        drop(views);
        let (ok, its) = b.reach(&entries, from, &p)?;
        if ok && its <= EASY_ITERATIONS {
            log(&format!(
                "draw {i}: covered from {} ({its} iterations)",
                name(from)
            ));
            continue;
        }
        if ok {
            entries.push(b.entry(p, from));
            log(&format!(
                "draw {i}: entry {} from {} ({its} iterations)",
                entries.len() - 1,
                name(from)
            ));
            continue;
        }
        log(&format!(
            "draw {i}: not reached from {} ({its} iterations): bisecting",
            name(from)
        ));
        let start = from.map_or_else(ghv_core::ocp::seed::seed_params, |k| entries[k].params);
        let mid = Params::blend(&start, &p, 0.5);
        let got = match b.grow(&mut entries, from, &mid, BISECTION_DEPTH - 1, log)? {
            Some(k) => b.grow(&mut entries, Some(k), &p, BISECTION_DEPTH - 1, log)?,
            None => None,
        };
        if got.is_none() {
            log(&format!("draw {i}: left out (not reached)"));
        }
    }
    Ok(entries)
}

/// The cold problem of one continuation of the build (and of its re-derivation) towards `to`:
/// on [`ATLAS_INTERVALS`] intervals, with [`build_continuation_settings`] (the settings the
/// shipped entries were reached with).
fn build_problem<'m>(
    models: ghv_core::dynamics::Models<'m>,
    to: &Params,
) -> ColdProblem<'m, NoLog> {
    let mut pb = ColdProblem {
        m_max: ATLAS_INTERVALS,
        ..ColdProblem::new(models, Scales::new(ATLAS_WEIGHT_LB), *to, ATLAS_INTERVALS)
    };
    pb.settings.continuation = build_continuation_settings();
    pb
}

/// Re-derives every entry of `atlas` from its parent's stored data the way the build reached
/// it: for each, whether it converged and the largest difference of its nodes from the stored
/// ones (each component relative to max(1, |stored|)).
pub fn rederive_atlas(atlas: &[AtlasEntry<'_>]) -> Result<Vec<(bool, f64)>, PlanError> {
    let set = ModelSet::default();
    let models = set.models();
    let mut ws = AscentWorkspace::<{ crate::CAP }>::new_boxed();
    let mut out = Vec::with_capacity(atlas.len());
    for e in atlas {
        let parent = e.parent.map(|k| &atlas[k as usize]);
        let from = parent.map_or_else(ghv_core::ocp::seed::seed_params, |p| p.params);
        let mut pb = build_problem(models, &e.params);
        let att = continue_from_entry(
            &mut ws,
            &mut pb,
            parent,
            &from,
            ColdStage::FromAtlas(0),
            BUILD_ITERATIONS,
        )?;
        let mut worst: f64 = 0.0;
        if att.converged && ws.m + 1 == e.nodes.len() {
            for (n, s) in ws.solution().iter().zip(e.nodes) {
                for i in 0..NY {
                    let s = f64::from(s[i]);
                    worst = worst.max((n[i] - s).abs() / s.abs().max(1.0));
                }
            }
        } else {
            worst = f64::INFINITY;
        }
        out.push((att.converged, worst));
    }
    Ok(out)
}

/// The Rust source of `crates/ghv-core/src/ocp/atlas_data.rs` for these entries.
pub fn atlas_source(entries: &[BuiltEntry]) -> String {
    use std::fmt::Write as _;
    let mut s = String::new();
    let _ = writeln!(
        s,
        "// Generated by `ghv atlas build` (seed {ATLAS_BUILD_SEED:#x}, {ATLAS_BUILD_DRAWS} draws): \
         the solution atlas. Do not edit by hand.\n"
    );
    for (k, e) in entries.iter().enumerate() {
        let _ = writeln!(s, "static N{k}: [[f32; {NY}]; {}] = [", e.nodes.len());
        for n in &e.nodes {
            let row: Vec<String> = n.iter().map(|v| format!("{v:?}")).collect();
            let _ = writeln!(s, "    [{}],", row.join(", "));
        }
        let _ = writeln!(s, "];");
        let _ = writeln!(s, "static C{k}: [[f32; 2]; {}] = [", e.controls.len());
        for c in &e.controls {
            let _ = writeln!(s, "    [{:?}, {:?}],", c[0], c[1]);
        }
        let _ = writeln!(s, "];");
    }
    let _ = writeln!(s, "\n/// The atlas entries.");
    let _ = writeln!(
        s,
        "pub static ATLAS_ENTRIES: [AtlasEntry<'static>; {}] = [",
        entries.len()
    );
    for (k, e) in entries.iter().enumerate() {
        let p = &e.params;
        let t = &p.target;
        let _ = writeln!(
            s,
            "    AtlasEntry {{\n        params: Params {{\n            altitude: {:?},\n            \
             speed: {:?},\n            flight_path: {:?},\n            heading: {:?},\n            \
             latitude: {:?},\n            longitude: {:?},\n            mass: {:?},\n            \
             target: Target {{\n                radius: {:?},\n                speed: {:?},\n                \
             inclination: {:?},\n                flight_path: {:?},\n            }},\n            \
             omega: {:?},\n            eps_alpha: {:?},\n            alpha_min: {:?},\n            \
             alpha_max: {:?},\n        }},\n        parent: {:?},\n        reach: AtlasReach::Straight,\n        \
             nodes: &N{k},\n        controls: &C{k},\n    }},",
            p.altitude,
            p.speed,
            p.flight_path,
            p.heading,
            p.latitude,
            p.longitude,
            p.mass,
            t.radius,
            t.speed,
            t.inclination,
            t.flight_path,
            p.omega,
            p.eps_alpha,
            p.alpha_min,
            p.alpha_max,
            e.parent,
        );
    }
    let _ = writeln!(s, "];");
    s
}
