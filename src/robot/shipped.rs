//! Layer 4 (robot). The models shipped in `models/`, compiled into the library so that a
//! model name works from any directory.

use super::{load_model, ModelError, Overrides, RobotModel};

/// `(name, sidecar text, description text)` of each shipped model (URDF, or MJCF for
/// `go2_mjcf`, `anymal_c_mjcf` and `h1`).
pub(crate) const SHIPPED: [(&str, &str, &str); 12] = [
    (
        "hyq",
        include_str!("../../models/hyq/model.toml"),
        include_str!("../../models/hyq/hyq_no_sensors.urdf"),
    ),
    (
        "anymal_b",
        include_str!("../../models/anymal_b/model.toml"),
        include_str!("../../models/anymal_b/anymal.urdf"),
    ),
    (
        "solo12",
        include_str!("../../models/solo12/model.toml"),
        include_str!("../../models/solo12/solo12.urdf"),
    ),
    (
        "g1",
        include_str!("../../models/g1/model.toml"),
        include_str!("../../models/g1/g1_29dof_rev_1_0.urdf"),
    ),
    (
        "go1",
        include_str!("../../models/go1/model.toml"),
        include_str!("../../models/go1/go1.urdf"),
    ),
    (
        "go2",
        include_str!("../../models/go2/model.toml"),
        include_str!("../../models/go2/go2.urdf"),
    ),
    (
        "a1",
        include_str!("../../models/a1/model.toml"),
        include_str!("../../models/a1/a1.urdf"),
    ),
    (
        "anymal_c",
        include_str!("../../models/anymal_c/model.toml"),
        include_str!("../../models/anymal_c/anymal.urdf"),
    ),
    (
        "talos",
        include_str!("../../models/talos/model.toml"),
        include_str!("../../models/talos/talos_reduced.urdf"),
    ),
    (
        "go2_mjcf",
        include_str!("../../models/go2_mjcf/model.toml"),
        include_str!("../../models/go2_mjcf/go2.xml"),
    ),
    (
        "anymal_c_mjcf",
        include_str!("../../models/anymal_c_mjcf/model.toml"),
        include_str!("../../models/anymal_c_mjcf/anymal_c.xml"),
    ),
    (
        "h1",
        include_str!("../../models/h1/model.toml"),
        include_str!("../../models/h1/h1.xml"),
    ),
];

/// Names of the shipped models.
pub fn names() -> Vec<&'static str> {
    SHIPPED.iter().map(|s| s.0).collect()
}

/// A shipped model by name, with design overrides; `None` when there is no such model.
pub fn shipped(name: &str, overrides: &Overrides) -> Option<Result<RobotModel, ModelError>> {
    SHIPPED
        .iter()
        .find(|s| s.0 == name)
        .map(|s| load_model(s.1, s.2, overrides, &format!("models/{}/model.toml", s.0)))
}
