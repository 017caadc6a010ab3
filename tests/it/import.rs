//! `legfeas model import`: limbs detected from the URDF alone equal the hand-written sidecars
//! of the shipped models; SRDF mistakes of the kinds real files have are caught and said;
//! hostile model files are refused quickly; an import never replaces a folder. (Every robot
//! of example-robot-data against Pinocchio: `scripts/check_models_pinocchio.py`, run by CI.)

use crate::common::repo;
use legfeas::app::models::{import_model, show_model, ImportRequest};
use legfeas::robot::import::{import, ImportOptions, Imported};
use legfeas::robot::srdf::Srdf;
use legfeas::robot::{urdf, ModelDescription, Overrides, Sidecar};
use std::collections::BTreeSet;
use std::time::Instant;

fn shipped(name: &str) -> (Sidecar, String) {
    let dir = repo().join("models").join(name);
    let text = std::fs::read_to_string(dir.join("model.toml")).unwrap();
    let side = Sidecar::parse(&text, "model.toml").unwrap();
    let urdf = std::fs::read_to_string(dir.join(&side.urdf)).unwrap();
    (side, urdf)
}

fn run_import(urdf_text: &str, srdf: Option<&str>) -> Result<Imported, String> {
    let u = urdf::parse(urdf_text, "x.urdf", "x.urdf").map_err(|e| e.to_string())?;
    let s = srdf
        .map(|t| Srdf::parse(t, "x.srdf"))
        .transpose()
        .map_err(|e| e.to_string())?;
    let opt = ImportOptions {
        name: "x",
        urdf: "x.urdf",
        srdf_file: Some("x.srdf"),
    };
    import(&u.tree, s.as_ref(), &opt, "x.urdf").map_err(|e| e.to_string())
}

/// (foot, joints) of each limb, as a set.
fn limbs(side: &Sidecar) -> BTreeSet<(String, Vec<String>)> {
    side.limbs
        .iter()
        .map(|l| (l.foot.clone(), l.joints.clone()))
        .collect()
}

/// Without an SRDF, the detected limbs (feet, joints in chain order) and trunk of HyQ,
/// ANYmal B and Solo-12 are those of their hand-written sidecars; the quadrupeds are named
/// lf/rf/lh/rh from their hips, and the imported sidecar builds.
#[test]
fn detected_limbs_equal_the_hand_written_sidecars() {
    for name in ["hyq", "anymal_b", "solo12"] {
        let (side, urdf_text) = shipped(name);
        let imp = run_import(&urdf_text, None).unwrap();
        assert_eq!(imp.sidecar.trunk, side.trunk, "{name}");
        assert_eq!(limbs(&imp.sidecar), limbs(&side), "{name}");
        let names: Vec<&str> = imp.sidecar.limbs.iter().map(|l| l.name.as_str()).collect();
        assert_eq!(names, ["lf", "rf", "lh", "rh"], "{name}");
        let text = toml::to_string(&imp.sidecar).unwrap();
        let built = ModelDescription::parse(&text, &urdf_text, "model.toml")
            .unwrap()
            .build(&Overrides::default())
            .unwrap();
        assert_eq!(built.limbs.len(), 4);
        // Hips by name token: HyQ's haa/hfe/kfe, ANYmal's and Solo's HAA/HFE/KFE.
        for class in ["haa", "hfe", "kfe"] {
            assert_eq!(imp.sidecar.joint_classes[class].len(), 4, "{name} {class}");
        }
    }
}

/// An SRDF in the style of example-robot-data's `hyq.srdf`, with its real mistake (the
/// `rh_leg` group's chain ends at `lh_foot`) and a solo8-style joint that the URDF lacks: the
/// end effector's parent link decides, the right hind limb gets the right hind joints, and
/// both mistakes are noted; the default pose is the `standing` group state.
#[test]
fn srdf_mistakes_are_caught_and_said() {
    let (side, urdf_text) = shipped("hyq");
    let srdf = r#"<robot name="hyq">
      <group name="lf_leg"><chain base_link="trunk" tip_link="lf_foot"/></group>
      <group name="rf_leg"><chain base_link="trunk" tip_link="rf_foot"/><joint name="rf_extra_joint"/></group>
      <group name="lh_leg"><chain base_link="trunk" tip_link="lh_foot"/></group>
      <group name="rh_leg"><chain base_link="trunk" tip_link="lh_foot"/></group>
      <group name="all_legs"><group name="lf_leg"/><group name="rf_leg"/><group name="lh_leg"/><group name="rh_leg"/><group name="all_legs"/></group>
      <group_state name="other" group="all_legs"><joint name="lf_hfe_joint" value="0.1"/></group_state>
      <group_state name="standing" group="all_legs">
        <joint name="lf_haa_joint" value="-0.2"/><joint name="lf_hfe_joint" value="0.75"/><joint name="lf_kfe_joint" value="-1.5"/>
        <joint name="rf_haa_joint" value="-0.2"/><joint name="rf_hfe_joint" value="0.75"/><joint name="rf_kfe_joint" value="-1.5"/>
        <joint name="lh_haa_joint" value="-0.2"/><joint name="lh_hfe_joint" value="-0.75"/><joint name="lh_kfe_joint" value="1.5"/>
        <joint name="rh_haa_joint" value="-0.2"/><joint name="rh_hfe_joint" value="-0.75"/><joint name="rh_kfe_joint" value="1.5"/>
      </group_state>
      <end_effector name="lf_foot" parent_link="lf_foot" group="lf_leg"/>
      <end_effector name="rf_foot" parent_link="rf_foot" group="rf_leg"/>
      <end_effector name="lh_foot" parent_link="lh_foot" group="lh_leg"/>
      <end_effector name="rh_foot" parent_link="rh_foot" group="rh_leg"/>
      <virtual_joint name="root_joint" type="floating" parent_frame="world" child_link="trunk"/>
    </robot>"#;
    let imp = run_import(&urdf_text, Some(srdf)).unwrap();
    assert_eq!(limbs(&imp.sidecar), limbs(&side));
    let notes = imp.notes.join("\n");
    assert!(
        notes.contains("group \"rh_leg\" gives") && notes.contains("the parent link decides"),
        "{notes}"
    );
    assert!(
        notes.contains("\"rf_extra_joint\" not in the URDF"),
        "{notes}"
    );
    let rh = imp.sidecar.limbs.iter().find(|l| l.name == "rh").unwrap();
    assert_eq!(rh.joints[0], "rh_haa_joint");
    assert_eq!(rh.default, [-0.2, -0.75, 1.5]);
    // A parent link that is not in the URDF and matches nothing is an error naming it.
    let bad = srdf.replace("parent_link=\"rh_foot\"", "parent_link=\"rear_right_paw\"");
    let e = run_import(&urdf_text, Some(&bad)).unwrap_err();
    assert!(
        e.contains("end_effector.rh_foot") && e.contains("\"rear_right_paw\" is not in the URDF"),
        "{e}"
    );
    // One with a suffix more in the URDF is taken, and said.
    let suffixed = srdf.replace("parent_link=\"rh_foot\"", "parent_link=\"rh_fo\"");
    let imp = run_import(&urdf_text, Some(&suffixed)).unwrap();
    assert_eq!(limbs(&imp.sidecar), limbs(&side));
    assert!(imp
        .notes
        .iter()
        .any(|n| n.contains("\"rh_fo\" is not in the URDF; took \"rh_foot\"")));
    // An SRDF without end effectors says how to go on.
    let e = run_import(&urdf_text, Some("<robot name='x'/>")).unwrap_err();
    assert!(
        e.contains("no <end_effector>") && e.contains("without --srdf"),
        "{e}"
    );
}

/// Model files are untrusted: an entity bomb, 10 000-deep nesting and a group cycle are
/// refused (or survived) within a second, with a message naming the file.
#[test]
fn hostile_model_files_are_refused_quickly() {
    let t = Instant::now();
    let bomb = r#"<?xml version="1.0"?>
<!DOCTYPE lolz [<!ENTITY lol "lol"><!ENTITY lol2 "&lol;&lol;&lol;&lol;&lol;&lol;&lol;&lol;&lol;&lol;">
<!ENTITY lol3 "&lol2;&lol2;&lol2;&lol2;&lol2;&lol2;&lol2;&lol2;&lol2;&lol2;">]>
<robot name="&lol3;"><link name="a"/></robot>"#;
    let e = urdf::parse(bomb, "bomb.urdf", "bomb.urdf")
        .unwrap_err()
        .to_string();
    assert!(e.contains("bomb.urdf") && e.contains("DTD"), "{e}");
    let deep = format!(
        "<robot name='d'>{}{}</robot>",
        "<link name='a'>".repeat(10_000),
        "</link>".repeat(10_000)
    );
    let e = urdf::parse(&deep, "deep.urdf", "deep.urdf")
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("deep.urdf") && e.contains("nested more than"),
        "{e}"
    );
    let e = Srdf::parse(&deep, "deep.srdf").unwrap_err().to_string();
    assert!(e.contains("nested more than"), "{e}");
    let (_, urdf_text) = shipped("hyq");
    let cycle = r#"<robot name="x"><group name="a"><group name="b"/></group><group name="b"><group name="a"/></group>
        <end_effector name="lf" parent_link="lf_foot" group="a"/></robot>"#;
    let imp = run_import(&urdf_text, Some(cycle)).unwrap();
    assert_eq!(imp.sidecar.limbs.len(), 1);
    let nan = shipped("hyq")
        .1
        .replacen("<origin xyz=\"", "<origin xyz=\"nan ", 1)
        .replacen("nan 0", "nan", 1);
    let e = urdf::parse(&nan, "nan.urdf", "nan.urdf")
        .unwrap_err()
        .to_string();
    assert!(e.contains("nan.urdf:") && e.contains("fix the URDF"), "{e}");
    assert!(t.elapsed().as_secs_f64() < 1.0, "{:?}", t.elapsed());
}

/// `model import` writes a folder that works as a model by path (`model show` on it), and a
/// second import into the same place is refused with the first left intact.
#[test]
fn import_writes_a_new_folder_only() {
    let out = std::env::temp_dir().join(format!("legfeas-import-test-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&out);
    let req = ImportRequest {
        urdf: repo().join("models/anymal_b/anymal.urdf"),
        srdf: None,
        name: Some("my_anymal".into()),
        out: out.clone(),
    };
    let report = import_model(&req).unwrap();
    assert_eq!(report.folder, out.join("my_anymal"));
    let sidecar = std::fs::read_to_string(out.join("my_anymal/model.toml")).unwrap();
    assert!(sidecar.starts_with("# Imported by `legfeas model import`"));
    let shown = show_model(out.join("my_anymal").to_str().unwrap()).unwrap();
    assert_eq!(shown.model.limbs.len(), 4);
    assert_eq!(shown.standing.status, "ok");
    assert!(shown.standing.margin.unwrap() > 0.05);
    let e = import_model(&req).unwrap_err().to_string();
    assert!(e.contains("exists already"), "{e}");
    assert_eq!(
        std::fs::read_to_string(out.join("my_anymal/model.toml")).unwrap(),
        sidecar
    );
    let leftovers: Vec<_> = std::fs::read_dir(&out)
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    assert_eq!(leftovers, ["my_anymal"]);
    let e = import_model(&ImportRequest {
        name: Some("../escape".into()),
        ..req.clone()
    })
    .unwrap_err()
    .to_string();
    assert!(e.contains("--name"), "{e}");
    std::fs::remove_dir_all(&out).unwrap();
}
