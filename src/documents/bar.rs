//! Wire shapes of the bar, the clamp and the model extensions, shared by every job kind that simulates a bar.

use serde::{Deserialize, Serialize};
use utoipa::ToSchema;

use super::DtoError;
use crate::physics::beam::{
    BeamTheory, BoreSpec, BoringBar, ClampSegment, ClampSpec, Material, PointMassSpec, Section, boring_bar::BarSpec,
};

/// The bar: geometry and material. Area and second moment default to the solid circle of `diameter_m`
/// (minus `bore_diameter_m` when given); give them explicitly for other sections (the thesis's bar uses
/// A = 1.64e-4 m², I = 2.84e-9 m⁴ with D = 16 mm).
#[derive(Debug, Clone, Serialize, Deserialize, ToSchema, PartialEq)]
#[serde(deny_unknown_fields)]
#[schema(example = json!({"overhang_m": 0.112, "diameter_m": 0.016, "area_m2": 1.64e-4, "second_moment_m4": 2.84e-9,
    "density_kg_m3": 7860, "youngs_modulus_pa": 2.0e11, "poisson_ratio": 0.33}))]
pub struct BarDoc {
    /// Free length L1 from the clamp mouth to the tip [m].
    pub overhang_m: f64,
    /// Outer diameter D [m].
    pub diameter_m: f64,
    /// Cross-section area A [m²]; default π(D² − d_bore²)/4.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub area_m2: Option<f64>,
    /// Second moment of area I [m⁴]; default π(D⁴ − d_bore⁴)/64.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub second_moment_m4: Option<f64>,
    /// Diameter of a bore along the whole bar [m] (coolant hole): used for the default A and I, and so that a partial
    /// bore wider than it (`model.bore`, the hollow-bar candidate) removes only the difference. When `area_m2` and
    /// `second_moment_m4` are given they must already include the hole.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub bore_diameter_m: Option<f64>,
    /// Density ρ [kg/m³].
    pub density_kg_m3: f64,
    /// Young's modulus E [Pa].
    pub youngs_modulus_pa: f64,
    /// Poisson ratio ν [-].
    pub poisson_ratio: f64,
    /// Timoshenko shear coefficient κ [-]; default Cowper's 6(1+ν)/(7+6ν) for a solid circle.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub shear_coefficient: Option<f64>,
}

/// One clamp segment.
#[derive(Debug, Clone, Serialize, Deserialize, ToSchema, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct ClampSegmentDoc {
    /// Length [m].
    pub length_m: f64,
    /// Winkler modulus k [N/m²] (force per unit length per unit deflection).
    pub winkler_modulus_n_m2: f64,
}

/// How the bar is held. `kind` = `winkler` (default): a bushing of `length_m` on a Winkler foundation of
/// `winkler_modulus_n_m2`, or several `segments` listed from the clamp mouth inward. `kind` = `rigid`: an ideal
/// clamp at the mouth (a cantilever of length `overhang_m`).
#[derive(Debug, Clone, Serialize, Deserialize, ToSchema, PartialEq)]
#[serde(deny_unknown_fields)]
#[schema(example = json!({"length_m": 0.105, "winkler_modulus_n_m2": 4.25e10}))]
pub struct ClampDoc {
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub kind: Option<ClampKindDoc>,
    /// Clamp length L2 [m] (single-segment Winkler clamp).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub length_m: Option<f64>,
    /// Winkler modulus k [N/m²] (single-segment Winkler clamp).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub winkler_modulus_n_m2: Option<f64>,
    /// Several segments, from the clamp mouth towards the back end.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub segments: Option<Vec<ClampSegmentDoc>>,
    /// Rotational spring at the clamp mouth [N·m/rad].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub mouth_rotational_spring_n_m_rad: Option<f64>,
}

#[derive(Debug, Clone, Copy, Serialize, Deserialize, ToSchema, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum ClampKindDoc {
    Winkler,
    Rigid,
}

#[derive(Debug, Clone, Copy, Serialize, Deserialize, ToSchema, PartialEq, Eq, Default)]
#[serde(rename_all = "snake_case")]
pub enum TheoryDoc {
    #[default]
    EulerBernoulli,
    Timoshenko,
}

/// A concentrated mass.
#[derive(Debug, Clone, Serialize, Deserialize, ToSchema, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct PointMassDoc {
    /// Distance from the tip [m] (0 = at the tip).
    #[serde(default)]
    pub position_from_tip_m: f64,
    /// Mass [kg].
    pub mass_kg: f64,
    /// Rotary inertia about the bending axis [kg·m²]; default 0.
    #[serde(default)]
    pub rotary_inertia_kg_m2: f64,
}

/// A bore (hollow section) over part of the bar, e.g. the impact damper's cavity.
#[derive(Debug, Clone, Serialize, Deserialize, ToSchema, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct BoreDoc {
    /// Bore diameter [m].
    pub inner_diameter_m: f64,
    /// Distance from the tip to the bore's end nearest the tip [m].
    #[serde(default)]
    pub start_from_tip_m: f64,
    /// Axial length [m].
    pub length_m: f64,
}

/// Optional parts of the model (all default off).
#[derive(Debug, Clone, Serialize, Deserialize, ToSchema, PartialEq, Default)]
#[serde(deny_unknown_fields)]
pub struct ModelDoc {
    /// Beam theory; default `euler_bernoulli` (the thesis's).
    #[serde(default)]
    pub theory: TheoryDoc,
    /// A mass at the tip (its `position_from_tip_m` must be 0 or absent).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub tip_mass: Option<PointMassDoc>,
    /// Masses along the bar.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub point_masses: Vec<PointMassDoc>,
    /// A bore over part of the bar.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub bore: Option<BoreDoc>,
}

/// Build the domain bar from the wire pieces; every check names the JSON pointer of the field.
pub fn boring_bar(bar: &BarDoc, clamp: &ClampDoc, model: Option<&ModelDoc>) -> Result<BoringBar, DtoError> {
    let d = bar.diameter_m;
    let bore = bar.bore_diameter_m.unwrap_or(0.0);
    if let Some(b) = bar.bore_diameter_m
        && (!b.is_finite() || b < 0.0 || b >= d)
    {
        return Err(DtoError::new(
            "/bar/bore_diameter_m",
            format!("must be >= 0 and smaller than diameter_m ({d} m), got {b}"),
        ));
    }
    let nu = bar.poisson_ratio;
    let default = Section::hollow_circle(d, bore, nu);
    let section = Section {
        area_m2: bar.area_m2.unwrap_or(default.area_m2),
        second_moment_m4: bar.second_moment_m4.unwrap_or(default.second_moment_m4),
        shear_coefficient: bar.shear_coefficient.unwrap_or(default.shear_coefficient),
    };
    let clamp_spec = match clamp.kind.unwrap_or(ClampKindDoc::Winkler) {
        ClampKindDoc::Rigid => {
            for (f, present) in [
                ("length_m", clamp.length_m.is_some()),
                ("winkler_modulus_n_m2", clamp.winkler_modulus_n_m2.is_some()),
                ("segments", clamp.segments.is_some()),
            ] {
                if present {
                    return Err(DtoError::new(format!("/clamp/{f}"), "not used by a rigid clamp; remove it".into()));
                }
            }
            ClampSpec::Rigid
        }
        ClampKindDoc::Winkler => match (&clamp.segments, clamp.length_m, clamp.winkler_modulus_n_m2) {
            (Some(segs), None, None) => ClampSpec::Winkler {
                segments: segs
                    .iter()
                    .map(|s| ClampSegment { length_m: s.length_m, winkler_modulus_n_m2: s.winkler_modulus_n_m2 })
                    .collect(),
            },
            (Some(_), _, _) => {
                return Err(DtoError::new(
                    "/clamp/segments",
                    "give either segments or length_m + winkler_modulus_n_m2, not both".into(),
                ));
            }
            (None, Some(l), Some(k)) => {
                ClampSpec::Winkler { segments: vec![ClampSegment { length_m: l, winkler_modulus_n_m2: k }] }
            }
            (None, None, _) => {
                return Err(DtoError::new("/clamp/length_m", "required for a Winkler clamp".into()));
            }
            (None, _, None) => {
                return Err(DtoError::new("/clamp/winkler_modulus_n_m2", "required for a Winkler clamp".into()));
            }
        },
    };
    let m = model.cloned().unwrap_or_default();
    if let Some(t) = &m.tip_mass
        && t.position_from_tip_m != 0.0
    {
        return Err(DtoError::new(
            "/model/tip_mass/position_from_tip_m",
            "a tip mass sits at the tip; use point_masses for other positions".into(),
        ));
    }
    let pm = |p: &PointMassDoc| PointMassSpec {
        position_from_tip_m: p.position_from_tip_m,
        mass_kg: p.mass_kg,
        rotary_inertia_kg_m2: p.rotary_inertia_kg_m2,
    };
    let bb = BoringBar {
        bar: BarSpec {
            overhang_m: bar.overhang_m,
            diameter_m: d,
            section,
            material: Material {
                youngs_modulus_pa: bar.youngs_modulus_pa,
                density_kg_m3: bar.density_kg_m3,
                poisson_ratio: nu,
            },
            coolant_hole_diameter_m: bore,
        },
        clamp: clamp_spec,
        theory: match m.theory {
            TheoryDoc::EulerBernoulli => BeamTheory::EulerBernoulli,
            TheoryDoc::Timoshenko => BeamTheory::Timoshenko,
        },
        bore: m.bore.as_ref().map(|b| BoreSpec {
            inner_diameter_m: b.inner_diameter_m,
            start_from_tip_m: b.start_from_tip_m,
            length_m: b.length_m,
        }),
        tip_mass: m.tip_mass.as_ref().map(pm),
        point_masses: m.point_masses.iter().map(pm).collect(),
        mouth_rotational_spring_n_m_rad: clamp.mouth_rotational_spring_n_m_rad,
    };
    // full validation happens once, in the domain constructor; map its dotted names to this document's pointers
    bb.beam_model().map_err(|e| DtoError::from_beam(e, "/model"))?;
    Ok(bb)
}
