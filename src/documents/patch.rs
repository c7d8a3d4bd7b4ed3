//! Partial bar, clamp and model objects: the JSON merge patches (RFC 7396) of a reconcile record's `overrides`.
//!
//! Every field is optional; a field given `null` removes the baseline's value (back to its default), a field left out
//! keeps it. Nested objects (`tip_mass`, `bore`) are patched field by field; arrays (`segments`, `point_masses`)
//! are replaced whole, as RFC 7396 says. A patch serialises back to exactly the JSON it was read from (absent stays
//! absent, `null` stays `null`), which is what the merge applies.

use serde::{Deserialize, Deserializer, Serialize};
use utoipa::ToSchema;

use super::bar::{ClampKindDoc, ClampSegmentDoc, PointMassDoc, TheoryDoc};

/// `Some(None)` for an explicit `null`, `None` (through `default`) when the field is absent.
fn present<'de, D: Deserializer<'de>, T: Deserialize<'de>>(d: D) -> Result<Option<Option<T>>, D::Error> {
    Option::<T>::deserialize(d).map(Some)
}

/// A merge-patch field: absent, `null` (remove) or a value.
pub type Patch<T> = Option<Option<T>>;

/// Any subset of the bar's fields (see `BarDoc`).
#[derive(Debug, Clone, Serialize, Deserialize, ToSchema, PartialEq, Default)]
#[serde(deny_unknown_fields)]
pub struct BarPatchDoc {
    /// Free length L1 from the clamp mouth to the tip [m].
    #[serde(default, deserialize_with = "present", skip_serializing_if = "Option::is_none")]
    pub overhang_m: Patch<f64>,
    /// Outer diameter D [m].
    #[serde(default, deserialize_with = "present", skip_serializing_if = "Option::is_none")]
    pub diameter_m: Patch<f64>,
    /// Cross-section area A [m²].
    #[serde(default, deserialize_with = "present", skip_serializing_if = "Option::is_none")]
    pub area_m2: Patch<f64>,
    /// Second moment of area I [m⁴].
    #[serde(default, deserialize_with = "present", skip_serializing_if = "Option::is_none")]
    pub second_moment_m4: Patch<f64>,
    /// Diameter of a bore along the whole bar [m].
    #[serde(default, deserialize_with = "present", skip_serializing_if = "Option::is_none")]
    pub bore_diameter_m: Patch<f64>,
    /// Density ρ [kg/m³].
    #[serde(default, deserialize_with = "present", skip_serializing_if = "Option::is_none")]
    pub density_kg_m3: Patch<f64>,
    /// Young's modulus E [Pa].
    #[serde(default, deserialize_with = "present", skip_serializing_if = "Option::is_none")]
    pub youngs_modulus_pa: Patch<f64>,
    /// Poisson ratio ν [-].
    #[serde(default, deserialize_with = "present", skip_serializing_if = "Option::is_none")]
    pub poisson_ratio: Patch<f64>,
    /// Timoshenko shear coefficient κ [-].
    #[serde(default, deserialize_with = "present", skip_serializing_if = "Option::is_none")]
    pub shear_coefficient: Patch<f64>,
}

/// Any subset of the clamp's fields (see `ClampDoc`); `segments` replaces the list whole.
#[derive(Debug, Clone, Serialize, Deserialize, ToSchema, PartialEq, Default)]
#[serde(deny_unknown_fields)]
pub struct ClampPatchDoc {
    #[serde(default, deserialize_with = "present", skip_serializing_if = "Option::is_none")]
    pub kind: Patch<ClampKindDoc>,
    /// Clamp length L2 [m].
    #[serde(default, deserialize_with = "present", skip_serializing_if = "Option::is_none")]
    pub length_m: Patch<f64>,
    /// Winkler modulus k [N/m²].
    #[serde(default, deserialize_with = "present", skip_serializing_if = "Option::is_none")]
    pub winkler_modulus_n_m2: Patch<f64>,
    /// Segments from the clamp mouth towards the back end (replaces the baseline's list).
    #[serde(default, deserialize_with = "present", skip_serializing_if = "Option::is_none")]
    pub segments: Patch<Vec<ClampSegmentDoc>>,
    /// Rotational spring at the clamp mouth [N·m/rad].
    #[serde(default, deserialize_with = "present", skip_serializing_if = "Option::is_none")]
    pub mouth_rotational_spring_n_m_rad: Patch<f64>,
}

/// Any subset of a point mass's fields (see `PointMassDoc`).
#[derive(Debug, Clone, Serialize, Deserialize, ToSchema, PartialEq, Default)]
#[serde(deny_unknown_fields)]
pub struct PointMassPatchDoc {
    /// Distance from the tip [m].
    #[serde(default, deserialize_with = "present", skip_serializing_if = "Option::is_none")]
    pub position_from_tip_m: Patch<f64>,
    /// Mass [kg].
    #[serde(default, deserialize_with = "present", skip_serializing_if = "Option::is_none")]
    pub mass_kg: Patch<f64>,
    /// Rotary inertia about the bending axis [kg·m²].
    #[serde(default, deserialize_with = "present", skip_serializing_if = "Option::is_none")]
    pub rotary_inertia_kg_m2: Patch<f64>,
}

/// Any subset of a partial bore's fields (see `BoreDoc`).
#[derive(Debug, Clone, Serialize, Deserialize, ToSchema, PartialEq, Default)]
#[serde(deny_unknown_fields)]
pub struct BorePatchDoc {
    /// Bore diameter [m].
    #[serde(default, deserialize_with = "present", skip_serializing_if = "Option::is_none")]
    pub inner_diameter_m: Patch<f64>,
    /// Distance from the tip to the bore's end nearest the tip [m].
    #[serde(default, deserialize_with = "present", skip_serializing_if = "Option::is_none")]
    pub start_from_tip_m: Patch<f64>,
    /// Axial length [m].
    #[serde(default, deserialize_with = "present", skip_serializing_if = "Option::is_none")]
    pub length_m: Patch<f64>,
}

/// Any subset of the model extensions (see `ModelDoc`); `point_masses` replaces the list whole.
#[derive(Debug, Clone, Serialize, Deserialize, ToSchema, PartialEq, Default)]
#[serde(deny_unknown_fields)]
pub struct ModelPatchDoc {
    #[serde(default, deserialize_with = "present", skip_serializing_if = "Option::is_none")]
    pub theory: Patch<TheoryDoc>,
    /// Patched field by field into the baseline's tip mass (or a new one: then `mass_kg` is needed).
    #[serde(default, deserialize_with = "present", skip_serializing_if = "Option::is_none")]
    pub tip_mass: Patch<PointMassPatchDoc>,
    #[serde(default, deserialize_with = "present", skip_serializing_if = "Option::is_none")]
    pub point_masses: Patch<Vec<PointMassDoc>>,
    /// Patched field by field into the baseline's bore (or a new one: then its diameter and length are needed).
    #[serde(default, deserialize_with = "present", skip_serializing_if = "Option::is_none")]
    pub bore: Patch<BorePatchDoc>,
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Absent stays absent, `null` stays `null`, values stay values: the patch the merge applies is the one sent.
    #[test]
    fn a_patch_serialises_to_what_it_was_read_from() {
        for text in [r#"{"overhang_m":0.048}"#, r#"{"area_m2":null,"overhang_m":0.1}"#, r#"{}"#] {
            let p: BarPatchDoc = serde_json::from_str(text).unwrap();
            let back: serde_json::Value = serde_json::to_value(&p).unwrap();
            assert_eq!(back, serde_json::from_str::<serde_json::Value>(text).unwrap(), "{text}");
        }
        let m: ModelPatchDoc = serde_json::from_str(r#"{"tip_mass":{"mass_kg":0.05},"bore":null}"#).unwrap();
        assert_eq!(m.tip_mass, Some(Some(PointMassPatchDoc { mass_kg: Some(Some(0.05)), ..Default::default() })));
        assert_eq!(m.bore, Some(None));
        assert!(serde_json::from_str::<BarPatchDoc>(r#"{"overhang":0.1}"#).is_err(), "a typo is an error");
    }
}
