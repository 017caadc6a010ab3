//! Layer 6 (analysis) — the wrench-polytope analysis (thesis Ch. 4): the FWP of a set of
//! contacts, the CWC capped like it and the AWP, and feasibility factors of wrenches against
//! each. [`rate`] is the whole analysis (`eval`'s `wrench_polytope` problem rates arbitrary
//! wrenches); [`static_factor`] is what a job row holds: the factors of the stance's static
//! gravito-inertial wrench about the vertex means.

use crate::feasibility::{Contact, FrictionModel, Stance};
use crate::lp::Backend;
use crate::math::Vec3;
use crate::wrench::{
    capped_cwc, chebyshev_centre, factor_direct, factor_from_vertices, gravito_inertial,
    polytope_face_form, vertex_mean, wrench_polytope, Centre, FaceForm, Wrench, WrenchPolytope,
    WrenchSet, WrenchStatus,
};

/// What to compute for a set of contacts.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RateSettings {
    /// The centre about which the FWP and the CWC are scaled (the AWP: its vertex mean).
    pub centre: Centre,
    /// Also compute the face forms of the FWP and the CWC (by double description).
    pub with_face_form: bool,
    pub backend: Backend,
}

/// The three polytopes of a set of contacts and the factors of the wrenches rated.
#[derive(Clone, Debug, PartialEq)]
pub struct Rated {
    pub fwp: WrenchPolytope,
    pub cwc: WrenchPolytope,
    pub awp: WrenchPolytope,
    /// One factor per wrench against each polytope (`None` where the polytope failed or the
    /// wrench is off a flat polytope's span).
    pub factors: Vec<Option<f64>>,
    pub cwc_factors: Vec<Option<f64>>,
    pub awp_factors: Vec<Option<f64>>,
    /// The centres used (FWP, CWC); `None` when the polytope failed.
    pub centres: [Option<Wrench>; 2],
    /// With `with_face_form` (or a Chebyshev centre): FWP and CWC face forms; `None` where
    /// the double description gave up.
    pub face_forms: [Option<FaceForm>; 2],
}

/// The FWP, capped CWC and AWP of `contacts`, and the factor of each of `wrenches` against
/// each (from the vertices, Eq. 4-38).
pub fn rate(
    contacts: &[Contact],
    friction: FrictionModel,
    wrenches: &[Wrench],
    s: &RateSettings,
) -> Rated {
    let b = s.backend;
    let fwp = wrench_polytope(contacts, friction, WrenchSet::Feasible, b);
    let cwc = capped_cwc(contacts, friction, &fwp, b);
    let awp = wrench_polytope(contacts, friction, WrenchSet::Actuation, b);
    let need_h = s.with_face_form || s.centre == Centre::Chebyshev;
    let face = |poly: &WrenchPolytope| {
        (need_h && poly.status == WrenchStatus::Ok)
            .then(|| polytope_face_form(&poly.vertices, crate::bounds::MAX_DD_RAYS))
            .flatten()
    };
    let face_forms = [face(&fwp), face(&cwc)];
    let centre = |poly: &WrenchPolytope, h: &Option<FaceForm>| -> Option<Wrench> {
        if poly.status != WrenchStatus::Ok {
            return None;
        }
        match s.centre {
            Centre::VertexMean => Some(vertex_mean(&poly.vertices)),
            Centre::Chebyshev => h.as_ref().and_then(|h| chebyshev_centre(h, b)),
        }
    };
    let centres = [centre(&fwp, &face_forms[0]), centre(&cwc, &face_forms[1])];
    let factors_of = |poly: &WrenchPolytope, c: &Option<Wrench>| -> Vec<Option<f64>> {
        match c {
            Some(c) => wrenches
                .iter()
                .map(|w| factor_from_vertices(&poly.vertices, c, w, b))
                .collect(),
            None => vec![None; wrenches.len()],
        }
    };
    let awp_centre = (awp.status == WrenchStatus::Ok).then(|| vertex_mean(&awp.vertices));
    Rated {
        factors: factors_of(&fwp, &centres[0]),
        cwc_factors: factors_of(&cwc, &centres[1]),
        awp_factors: factors_of(&awp, &awp_centre),
        fwp,
        cwc,
        awp,
        centres,
        face_forms,
    }
}

/// The wrench-polytope outcome of one stance.
#[derive(Clone, Debug, PartialEq)]
pub struct StaticFactor {
    pub status: WrenchStatus,
    /// The FWP's vertex count (when it was built).
    pub vertices: Option<usize>,
    /// `s` of the static wrench against the FWP, and against the capped CWC (`None` where
    /// the polytope failed or the wrench is off a flat polytope's span).
    pub factor: Option<f64>,
    pub cwc_factor: Option<f64>,
}

/// The FWP of `stance` and the factors of the static wrench of its mass at `com`, about the
/// vertex means, from the contacts' H forms (no LP over the vertices: the same factor as
/// [`rate`]'s, tested against it).
pub fn static_factor(stance: &Stance, com: Vec3, backend: Backend) -> StaticFactor {
    let fwp = wrench_polytope(
        &stance.contacts,
        stance.friction,
        WrenchSet::Feasible,
        backend,
    );
    let mut out = StaticFactor {
        status: fwp.status,
        vertices: None,
        factor: None,
        cwc_factor: None,
    };
    if fwp.status == WrenchStatus::Ok {
        let w = gravito_inertial(stance.mass, com, [0.0; 3], [0.0; 3], stance.gravity);
        let c = vertex_mean(&fwp.vertices);
        out.vertices = Some(fwp.vertices.len());
        out.factor = factor_direct(&fwp.cones, &c, &w, backend);
        let cwc = capped_cwc(&stance.contacts, stance.friction, &fwp, backend);
        if cwc.status == WrenchStatus::Ok {
            let cc = vertex_mean(&cwc.vertices);
            out.cwc_factor = factor_direct(&cwc.cones, &cc, &w, backend);
        }
    }
    out
}

/// The row of the wrench-polytope analysis of the stance `ms`.
pub fn row(ms: &crate::robot::stance::ModelStance, backend: Backend) -> super::Row {
    if !ms.stance.shared.is_empty() {
        // A sole's corners share one limb's torques: no per-contact force polytope.
        return super::Row::failed(
            "unsupported",
            "wrench polytopes of limbs with soles are not built (a sole's corners share the limb's torques); remove the sole from the model for this analysis".into(),
        );
    }
    let f = static_factor(&ms.stance, ms.com, backend);
    super::Row {
        status: f.status.name().into(),
        com: Some(ms.com),
        mass: Some(ms.stance.mass),
        wrench_vertices: f.vertices.map(|n| n as u32),
        feasibility_factor: f.factor,
        cwc_factor: f.cwc_factor,
        ..super::Row::default()
    }
}

/// The settings of the wrench-polytope analysis of a job: the solver of its LPs.
#[derive(Clone, Debug, Default, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct WrenchSettings {
    /// `"auto"` (default) or `"clarabel"`.
    pub solver: Option<String>,
}

/// The kind: the FWP's vertices and the feasibility factor of the static gravito-inertial
/// wrench.
pub(crate) const WRENCH_POLYTOPE: super::registry::Kind = super::registry::Kind {
    name: "wrench_polytope",
    keys: super::registry::fields_of::<WrenchSettings>,
    resolve: |v| {
        let s: WrenchSettings = super::registry::typed(v)?;
        Ok(super::Analysis::WrenchPolytope {
            backend: super::backend(s.solver.as_deref())?,
        })
    },
};
