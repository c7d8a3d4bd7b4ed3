//! The thesis's boring bar held in a bushing, and the extensions reconcile needs, as one validated configuration.
//!
//! Geometry (thesis Fig. 8, seed-notes): z = 0 at the back end of the clamp, the clamp occupies 0 ≤ z ≤ L2 and is a
//! Winkler foundation, the overhang L2 ≤ z ≤ L2 + L1 is free, the tip is at z = L2 + L1, both ends are free.
//! Positions users give (balls, sensors, point masses, bores) are measured **from the tip**, as on the shop floor.
//!
//! Extensions (each optional, each a part of the same [`BeamModel`]):
//! * Timoshenko theory (shear + rotary inertia), shear coefficient from Cowper unless given;
//! * a tip mass with rotary inertia (head, insert, screw);
//! * point masses at given positions (sensor, balls lumped);
//! * a bore over a given length (the impact-damper cavity), section reduced by the hole;
//! * a clamp of several segments with different moduli (stiff mouth land), or a rigid (ideal) clamp;
//! * a rotational spring at the clamp mouth.

use super::BeamError;
use super::model::{Attachment, BeamModel, BeamTheory, EndSupport, Material, Section, Span};

/// The bar itself.
#[derive(Debug, Clone, PartialEq)]
pub struct BarSpec {
    /// Free length L1 from the clamp mouth to the tip [m].
    pub overhang_m: f64,
    /// Outer diameter D [m] (geometry, L/D, cavity fit; also the section when area/I are not given).
    pub diameter_m: f64,
    /// Section used for bending (given A, I, or computed from D).
    pub section: Section,
    pub material: Material,
    /// A hole along the whole bar (coolant) already accounted for in `section` [m]; 0 if none. A partial bore
    /// ([`BoreSpec`]) wider than it removes only the difference.
    pub coolant_hole_diameter_m: f64,
}

/// One stretch of the clamp.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ClampSegment {
    pub length_m: f64,
    /// Winkler modulus k [N/m²].
    pub winkler_modulus_n_m2: f64,
}

/// How the bar is held.
#[derive(Debug, Clone, PartialEq)]
pub enum ClampSpec {
    /// Bushing as a Winkler foundation, segments listed **from the clamp mouth towards the back end**.
    Winkler { segments: Vec<ClampSegment> },
    /// Ideal clamp at the mouth (deflection and slope zero): a cantilever of length L1.
    Rigid,
}

/// A bore (hollow section) over part of the bar.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BoreSpec {
    pub inner_diameter_m: f64,
    /// Distance from the tip to the bore's start nearest the tip [m].
    pub start_from_tip_m: f64,
    /// Axial length [m].
    pub length_m: f64,
}

/// A concentrated mass placed from the tip.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PointMassSpec {
    pub position_from_tip_m: f64,
    pub mass_kg: f64,
    pub rotary_inertia_kg_m2: f64,
}

/// A boring bar in its clamp, with optional extensions.
#[derive(Debug, Clone, PartialEq)]
pub struct BoringBar {
    pub bar: BarSpec,
    pub clamp: ClampSpec,
    pub theory: BeamTheory,
    pub bore: Option<BoreSpec>,
    /// Mass at the tip (position 0 from the tip).
    pub tip_mass: Option<PointMassSpec>,
    pub point_masses: Vec<PointMassSpec>,
    /// Rotational spring at the clamp mouth [N·m/rad].
    pub mouth_rotational_spring_n_m_rad: Option<f64>,
}

/// Plausible physical ranges; values outside are rejected, never clamped.
pub mod limits {
    pub const LENGTH_MAX_M: f64 = 20.0;
    pub const DIAMETER_MAX_M: f64 = 2.0;
    pub const YOUNGS_MIN_PA: f64 = 1.0e8;
    pub const YOUNGS_MAX_PA: f64 = 2.0e12;
    pub const DENSITY_MIN_KG_M3: f64 = 100.0;
    pub const DENSITY_MAX_KG_M3: f64 = 25_000.0;
    pub const WINKLER_MAX_N_M2: f64 = 1.0e15;
}

fn finite_positive(field: &str, v: f64, max: f64) -> Result<(), BeamError> {
    if !v.is_finite() {
        return Err(BeamError::invalid(field, format!("must be a finite number, got {v}")));
    }
    if v <= 0.0 {
        return Err(BeamError::invalid(field, format!("must be > 0, got {v}")));
    }
    if v > max {
        return Err(BeamError::invalid(field, format!("{v} is beyond the plausible maximum {max}")));
    }
    Ok(())
}

impl BoringBar {
    /// The thesis's standard bar (Section 3.2): D = 16 mm, A = 1.64e-4 m², I = 2.84e-9 m⁴, ρ = 7860 kg/m³,
    /// E = 2.0e11 Pa, ν = 0.33, clamp L2 = 0.105 m on k [N/m²], Euler–Bernoulli.
    pub fn thesis(overhang_m: f64, winkler_modulus_n_m2: f64) -> Self {
        BoringBar {
            bar: BarSpec {
                overhang_m,
                diameter_m: 0.016,
                section: Section {
                    area_m2: 1.64e-4,
                    second_moment_m4: 2.84e-9,
                    shear_coefficient: Section::cowper_solid_circle(0.33),
                },
                material: Material { youngs_modulus_pa: 2.0e11, density_kg_m3: 7860.0, poisson_ratio: 0.33 },
                coolant_hole_diameter_m: 0.0,
            },
            clamp: ClampSpec::Winkler { segments: vec![ClampSegment { length_m: 0.105, winkler_modulus_n_m2 }] },
            theory: BeamTheory::EulerBernoulli,
            bore: None,
            tip_mass: None,
            point_masses: Vec::new(),
            mouth_rotational_spring_n_m_rad: None,
        }
    }

    /// Clamp length L2 [m] (0 for a rigid clamp).
    pub fn clamp_length_m(&self) -> f64 {
        match &self.clamp {
            ClampSpec::Winkler { segments } => segments.iter().map(|s| s.length_m).sum(),
            ClampSpec::Rigid => 0.0,
        }
    }

    /// Axial coordinate of the tip, L2 + L1 [m].
    pub fn tip_z_m(&self) -> f64 {
        self.clamp_length_m() + self.bar.overhang_m
    }

    /// z [m] of a point `d` metres behind the tip.
    pub fn z_from_tip(&self, d_m: f64) -> f64 {
        self.tip_z_m() - d_m
    }

    /// Validate every field (names as in the job document) and build the beam.
    pub fn beam_model(&self) -> Result<BeamModel, BeamError> {
        use limits::*;
        let b = &self.bar;
        finite_positive("bar.overhang_m", b.overhang_m, LENGTH_MAX_M)?;
        finite_positive("bar.diameter_m", b.diameter_m, DIAMETER_MAX_M)?;
        finite_positive("bar.area_m2", b.section.area_m2, DIAMETER_MAX_M * DIAMETER_MAX_M)?;
        finite_positive("bar.second_moment_m4", b.section.second_moment_m4, DIAMETER_MAX_M.powi(4))?;
        let m = &b.material;
        finite_positive("bar.density_kg_m3", m.density_kg_m3, DENSITY_MAX_KG_M3)?;
        if m.density_kg_m3 < DENSITY_MIN_KG_M3 {
            return Err(BeamError::invalid(
                "bar.density_kg_m3",
                format!("{} is below the plausible minimum {DENSITY_MIN_KG_M3}", m.density_kg_m3),
            ));
        }
        finite_positive("bar.youngs_modulus_pa", m.youngs_modulus_pa, YOUNGS_MAX_PA)?;
        if m.youngs_modulus_pa < YOUNGS_MIN_PA {
            return Err(BeamError::invalid(
                "bar.youngs_modulus_pa",
                format!("{} is below the plausible minimum {YOUNGS_MIN_PA}", m.youngs_modulus_pa),
            ));
        }
        if !m.poisson_ratio.is_finite() || m.poisson_ratio <= -1.0 || m.poisson_ratio >= 0.5 {
            return Err(BeamError::invalid(
                "bar.poisson_ratio",
                format!("must lie in (-1, 0.5), got {}", m.poisson_ratio),
            ));
        }
        if self.theory == BeamTheory::Timoshenko {
            finite_positive("bar.shear_coefficient", b.section.shear_coefficient, 2.0)?;
        }
        // Spans from the back end: clamp segments (reversed: the job lists them from the mouth), then the overhang.
        let mut spans: Vec<Span> = Vec::new();
        let (back_end, mut attachments) = match &self.clamp {
            ClampSpec::Winkler { segments } => {
                if segments.is_empty() {
                    return Err(BeamError::invalid("clamp.segments", "needs at least one segment".into()));
                }
                for (i, s) in segments.iter().enumerate().rev() {
                    let field = |f: &str| {
                        if segments.len() == 1 { format!("clamp.{f}") } else { format!("clamp.segments[{i}].{f}") }
                    };
                    finite_positive(&field("length_m"), s.length_m, LENGTH_MAX_M)?;
                    finite_positive(&field("winkler_modulus_n_m2"), s.winkler_modulus_n_m2, WINKLER_MAX_N_M2)?;
                    spans.push(Span {
                        length_m: s.length_m,
                        section: b.section,
                        foundation_n_m2: s.winkler_modulus_n_m2,
                    });
                }
                let mut att = Vec::new();
                if let Some(kr) = self.mouth_rotational_spring_n_m_rad {
                    finite_positive("mouth_rotational_spring_n_m_rad", kr, 1e12)?;
                    att.push(Attachment::RotationalSpring { z_m: self.clamp_length_m(), stiffness_n_m_rad: kr });
                }
                (EndSupport::Free, att)
            }
            ClampSpec::Rigid => match self.mouth_rotational_spring_n_m_rad {
                // a rigid clamp that lets the bar rotate against a spring: pinned + rotational spring
                Some(kr) => {
                    finite_positive("mouth_rotational_spring_n_m_rad", kr, 1e12)?;
                    (EndSupport::Pinned, vec![Attachment::RotationalSpring { z_m: 0.0, stiffness_n_m_rad: kr }])
                }
                None => (EndSupport::Clamped, Vec::new()),
            },
        };
        spans.push(Span { length_m: b.overhang_m, section: b.section, foundation_n_m2: 0.0 });
        let tip = self.tip_z_m();

        if let Some(bore) = &self.bore {
            spans = self.apply_bore(spans, bore)?;
        }
        let mut point = |field: String, p: &PointMassSpec| -> Result<(), BeamError> {
            let d = p.position_from_tip_m;
            if !d.is_finite() || d < 0.0 || d > tip {
                return Err(BeamError::invalid(
                    format!("{field}.position_from_tip_m"),
                    format!("{d} m is not on the bar (0 … {tip} m from the tip)"),
                ));
            }
            if !p.mass_kg.is_finite() || p.mass_kg < 0.0 || p.mass_kg > 1.0e3 {
                return Err(BeamError::invalid(
                    format!("{field}.mass_kg"),
                    format!("must be in [0, 1000] kg, got {}", p.mass_kg),
                ));
            }
            if !p.rotary_inertia_kg_m2.is_finite() || p.rotary_inertia_kg_m2 < 0.0 || p.rotary_inertia_kg_m2 > 1.0e2 {
                return Err(BeamError::invalid(
                    format!("{field}.rotary_inertia_kg_m2"),
                    format!("must be in [0, 100] kg·m², got {}", p.rotary_inertia_kg_m2),
                ));
            }
            attachments.push(Attachment::PointMass {
                z_m: tip - d,
                mass_kg: p.mass_kg,
                rotary_inertia_kg_m2: p.rotary_inertia_kg_m2,
            });
            Ok(())
        };
        if let Some(t) = &self.tip_mass {
            point("tip_mass".into(), &PointMassSpec { position_from_tip_m: 0.0, ..*t })?;
        }
        for (i, p) in self.point_masses.iter().enumerate() {
            point(format!("point_masses[{i}]"), p)?;
        }
        BeamModel::new(b.material, self.theory, spans, attachments, back_end, EndSupport::Free)
    }

    /// Split spans at the bore ends and give the bored part the hollow section.
    fn apply_bore(&self, spans: Vec<Span>, bore: &BoreSpec) -> Result<Vec<Span>, BeamError> {
        let b = &self.bar;
        let tip = self.tip_z_m();
        finite_positive("bore.inner_diameter_m", bore.inner_diameter_m, DIAMETER_MAX)?;
        if bore.inner_diameter_m >= b.diameter_m {
            return Err(BeamError::invalid(
                "bore.inner_diameter_m",
                format!("{} m must be smaller than the bar diameter {} m", bore.inner_diameter_m, b.diameter_m),
            ));
        }
        if !bore.start_from_tip_m.is_finite() || bore.start_from_tip_m < 0.0 {
            return Err(BeamError::invalid(
                "bore.start_from_tip_m",
                format!("must be >= 0, got {}", bore.start_from_tip_m),
            ));
        }
        finite_positive("bore.length_m", bore.length_m, limits::LENGTH_MAX_M)?;
        if bore.start_from_tip_m + bore.length_m > tip * (1.0 + 1e-12) {
            return Err(BeamError::invalid(
                "bore.length_m",
                format!(
                    "bore from {} m to {} m behind the tip runs past the back end ({tip} m)",
                    bore.start_from_tip_m,
                    bore.start_from_tip_m + bore.length_m
                ),
            ));
        }
        let di = bore.inner_diameter_m;
        let d0 = b.coolant_hole_diameter_m;
        if di <= d0 {
            return Err(BeamError::invalid(
                "bore.inner_diameter_m",
                format!("{di} m is not wider than the bar's coolant hole ({d0} m)"),
            ));
        }
        let hole_a = std::f64::consts::PI / 4.0 * (di * di - d0 * d0);
        let hole_i = std::f64::consts::PI / 64.0 * (di.powi(4) - d0.powi(4));
        let hollow = Section {
            area_m2: b.section.area_m2 - hole_a,
            second_moment_m4: b.section.second_moment_m4 - hole_i,
            shear_coefficient: {
                let full = Section::hollow_circle(b.diameter_m, di, b.material.poisson_ratio).shear_coefficient;
                // keep a user-given κ's deviation from Cowper's solid value
                full * b.section.shear_coefficient / Section::cowper_solid_circle(b.material.poisson_ratio)
            },
        };
        if hollow.area_m2 <= 0.0 || hollow.second_moment_m4 <= 0.0 {
            return Err(BeamError::invalid(
                "bore.inner_diameter_m",
                format!("a {di} m hole leaves no material in the given area/second moment"),
            ));
        }
        let (z_a, z_b) = ((tip - bore.start_from_tip_m - bore.length_m).max(0.0), tip - bore.start_from_tip_m);
        let mut out = Vec::new();
        let mut z0 = 0.0;
        for s in spans {
            let z1 = z0 + s.length_m;
            let cuts = [z0, z_a.clamp(z0, z1), z_b.clamp(z0, z1), z1];
            for w in cuts.windows(2) {
                let len = w[1] - w[0];
                if len <= 1e-12 * tip {
                    continue;
                }
                let mid = 0.5 * (w[0] + w[1]);
                let section = if mid > z_a && mid < z_b { hollow } else { s.section };
                out.push(Span { length_m: len, section, foundation_n_m2: s.foundation_n_m2 });
            }
            z0 = z1;
        }
        Ok(out)
    }
}

const DIAMETER_MAX: f64 = limits::DIAMETER_MAX_M;
