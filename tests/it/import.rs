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
        keyframe: None,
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
    // Groups that name their subgroup 50 times, 30 deep: each group is resolved once.
    let mut fan = String::from("<robot name='x'>");
    for k in 0..30 {
        fan.push_str(&format!(
            "<group name='g{k}'>{}</group>",
            format!("<group name='g{}'/>", k + 1).repeat(50)
        ));
    }
    fan.push_str("<group name='g30'><chain base_link='trunk' tip_link='lf_foot'/></group>");
    fan.push_str("<end_effector name='lf' parent_link='lf_foot' group='g0'/></robot>");
    let imp = run_import(&urdf_text, Some(&fan)).unwrap();
    assert_eq!(imp.sidecar.limbs[0].joints.len(), 3);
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
        description: repo().join("models/anymal_b/anymal.urdf"),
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

mod mjcf {
    use super::*;
    use legfeas::robot::mjcf::parse;
    use legfeas::robot::{no_includes, read_description};

    fn tree_of(xml: &str) -> legfeas::robot::mjcf::Mjcf {
        parse(xml, "t.xml", &no_includes).unwrap()
    }

    /// A child body turned 90° about z, written in each orientation form MJCF has (degrees
    /// and radians), puts its hinge frame's x axis along the parent's y.
    #[test]
    fn every_orientation_form_gives_the_same_rotation() {
        let forms = [
            ("radian", "quat=\"2 0 0 2\""),
            ("degree", "axisangle=\"0 0 1 90\""),
            ("radian", "axisangle=\"0 0 3 1.5707963267948966\""),
            ("degree", "euler=\"0 0 90\""),
            ("radian", "xyaxes=\"0 1 0 -1 0 0\""),
            // zaxis: the minimal rotation taking z to the given axis; x → y needs this one.
        ];
        for (angle, o) in forms {
            let xml = format!(
                r#"<mujoco><compiler angle="{angle}"/><worldbody><body name="a"><freejoint/>
                <body name="b" pos="1 0 0" {o}><joint name="j" axis="1 0 0"/>
                <inertial pos="0 0 0" mass="1"/></body></body></worldbody></mujoco>"#
            );
            let m = tree_of(&xml);
            let j = &m.tree.joints[m.tree.joint("j").unwrap()];
            let x = j.origin.rotation * nalgebra::Vector3::x();
            assert!((x - nalgebra::Vector3::y()).norm() < 1e-12, "{o}: {x:?}");
            assert!((j.origin.translation.vector - nalgebra::Vector3::x()).norm() < 1e-15);
        }
        // zaxis: z to x is a quarter turn about y.
        let m = tree_of(
            r#"<mujoco><worldbody><body name="a"><freejoint/><body name="b" zaxis="1 0 0"><joint name="j"/><inertial pos="0 0 0" mass="1"/></body></body></worldbody></mujoco>"#,
        );
        let j = &m.tree.joints[m.tree.joint("j").unwrap()];
        assert!(
            (j.origin.rotation * nalgebra::Vector3::z() - nalgebra::Vector3::x()).norm() < 1e-12
        );
        // Degrees are MuJoCo's default: a range of 90 is a quarter turn.
        let m = tree_of(
            r#"<mujoco><worldbody><body name="a"><freejoint/><body name="b"><joint name="j" range="-90 90"/><inertial pos="0 0 0" mass="1"/></body></body></worldbody></mujoco>"#,
        );
        let j = &m.tree.joints[m.tree.joint("j").unwrap()];
        assert!((j.upper - std::f64::consts::FRAC_PI_2).abs() < 1e-15);
    }

    /// Classes: an element's own class, else the nearest body's childclass, else main; an
    /// attribute from the first class up the nesting that sets it; an explicit attribute
    /// replaces the default whole. Actuators: a motor's ctrlrange × gear, a servo's
    /// forcerange, the tighter of both. A foot geom's class default `pos` places the foot.
    #[test]
    fn defaults_actuators_and_feet() {
        let xml = r#"<mujoco><compiler angle="radian"/>
          <default><joint axis="0 0 1"/>
            <default class="leg"><joint axis="0 1 0" range="-1 1"/>
              <default class="knee"><joint range="-2 0"/></default>
              <default class="foot"><geom pos="0 0 -0.3"/></default>
            </default>
          </default>
          <worldbody><body name="trunk" childclass="leg"><freejoint/><inertial pos="0 0 0" mass="10"/>
            <body name="hip" pos="0.2 0.1 0"><joint name="hip_j" axis="1 0 0"/><inertial pos="0 0 0" mass="1"/>
              <body name="shin" pos="0 0 -0.3"><joint name="knee_j" class="knee"/><inertial pos="0 0 -0.1" mass="0.5"/>
                <geom class="foot" size="0.02"/>
              </body></body></body></worldbody>
          <actuator><motor joint="hip_j" ctrlrange="-2 2" gear="10"/>
            <position joint="knee_j" kp="50" forcerange="-30 30" ctrlrange="-3 3"/></actuator>
          <keyframe><key name="home" qpos="0 0 0.5 1 0 0 0 0.1 -1.2"/></keyframe></mujoco>"#;
        let m = tree_of(xml);
        let j = |n: &str| &m.tree.joints[m.tree.joint(n).unwrap()];
        // hip: explicit axis, range from `leg`; knee: axis from `leg` (two levels up), range from `knee`.
        assert_eq!(j("hip_j").axis, nalgebra::Vector3::new(1.0, 0.0, 0.0));
        assert_eq!((j("hip_j").lower, j("hip_j").upper), (-1.0, 1.0));
        assert_eq!(j("knee_j").axis, nalgebra::Vector3::new(0.0, 1.0, 0.0));
        assert_eq!((j("knee_j").lower, j("knee_j").upper), (-2.0, 0.0));
        assert_eq!(j("hip_j").effort, 20.0);
        assert_eq!(j("knee_j").effort, 30.0);
        let foot = m.tree.link("shin_foot").unwrap();
        let fj = m.tree.joints.iter().find(|x| x.child == foot).unwrap();
        assert_eq!(
            fj.origin.translation.vector,
            nalgebra::Vector3::new(0.0, 0.0, -0.3)
        );
        let (name, q) = m.keyframe("t.xml").unwrap().unwrap();
        assert_eq!((name.as_str(), q["knee_j"]), ("home", -1.2));
        // A keyframe of the wrong length names the key and the layout.
        let bad = tree_of(&xml.replace("0 0 0.5 1 0 0 0 0.1 -1.2", "0 0 0.5 1 0 0 0 0.1"));
        let e = bad.keyframe("t.xml").unwrap_err().to_string();
        assert!(
            e.contains("keyframe.key.home") && e.contains("has 8 values") && e.contains("9"),
            "{e}"
        );
        // An unknown class is named.
        let e = parse(
            &xml.replace("class=\"knee\"/>", "class=\"kne\"/>"),
            "t.xml",
            &no_includes,
        )
        .unwrap_err()
        .to_string();
        assert!(e.contains("\"kne\", which no <default> defines"), "{e}");
    }

    /// Includes are spliced in place; a cycle is refused; the file reader keeps includes
    /// inside the model's folder.
    #[test]
    fn includes_are_spliced_and_guarded() {
        let main = r#"<mujoco><include file="body.xml"/><include file="act.xml"/></mujoco>"#;
        let files = |f: &str| -> Result<(String, String), legfeas::robot::ModelError> {
            let t = match f {
                "body.xml" => {
                    r#"<mujoco><worldbody><body name="a"><freejoint/><inertial pos="0 0 0" mass="2"/><body name="b"><joint name="j"/><inertial pos="0 0 0" mass="1"/></body></body></worldbody></mujoco>"#
                }
                "act.xml" => {
                    r#"<mujoco><actuator><motor joint="j" ctrlrange="-5 5"/></actuator></mujoco>"#
                }
                "loop.xml" => r#"<mujoco><include file="loop2.xml"/></mujoco>"#,
                "loop2.xml" => r#"<mujoco><include file="loop.xml"/></mujoco>"#,
                _ => {
                    return Err(legfeas::robot::ModelError::new(
                        f,
                        "include",
                        "no such file",
                    ))
                }
            };
            Ok((f.to_string(), t.to_string()))
        };
        let m = parse(main, "main.xml", &files).unwrap();
        assert_eq!(m.tree.joints[m.tree.joint("j").unwrap()].effort, 5.0);
        let e = parse(
            r#"<mujoco><include file="loop.xml"/></mujoco>"#,
            "main.xml",
            &files,
        )
        .unwrap_err()
        .to_string();
        assert!(e.contains("includes itself"), "{e}");
        let dir = std::env::temp_dir().join(format!("legfeas-inc-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        std::fs::write(dir.join("ok.xml"), "<mujoco/>").unwrap();
        let reader = legfeas::io::includes_in(&dir);
        assert!(reader("ok.xml").is_ok());
        for bad in ["../ok.xml", "/etc/passwd", "sub/../../x.xml"] {
            let e = reader(bad).unwrap_err().to_string();
            assert!(e.contains("inside the model's folder"), "{bad}: {e}");
        }
        std::fs::remove_dir_all(&dir).unwrap();
        // And through read_description, MJCF is told from URDF by its root element.
        let d = read_description(main, "main.xml", "main.xml", &files).unwrap();
        assert_eq!(d.tree.effort_source, "MJCF actuators");
    }

    /// The shipped MJCF models (MuJoCo Menagerie) have the totals that
    /// shared/models/mjcf/NOTICE.md states, and their torque limits from the actuators.
    #[test]
    fn shipped_mjcf_models_match_their_notice() {
        use legfeas::robot::kinematics::whole_body_com;
        for (name, mass, limits) in [
            (
                "go2_mjcf",
                15.206408,
                vec![("FL_hip_joint", 23.7), ("FL_calf_joint", 45.43)],
            ),
            (
                "anymal_c_mjcf",
                44.96518,
                vec![("LF_HAA", 80.0), ("RH_KFE", 80.0)],
            ),
            (
                "h1",
                51.437,
                vec![
                    ("left_knee", 300.0),
                    ("left_ankle", 40.0),
                    ("left_elbow", 18.0),
                ],
            ),
        ] {
            let m = legfeas::robot::shipped::shipped(name, &Overrides::default())
                .unwrap()
                .unwrap();
            let q: Vec<Vec<f64>> = m.limbs.iter().map(|l| l.default.clone()).collect();
            let (total, _) = whole_body_com(&m, &q, &[]);
            assert!((total - mass).abs() < 1e-9, "{name}: {total}");
            for (j, t) in limits {
                let joint = m
                    .limbs
                    .iter()
                    .flat_map(|l| &l.joints)
                    .find(|x| x.name == j)
                    .unwrap();
                assert_eq!((joint.torque_min, joint.torque_max), (-t, t), "{name} {j}");
            }
            assert_eq!(m.torque_source, "MJCF actuators");
        }
    }
}

/// Bad model files, through `legfeas model import`: exit 2, and one line that names the
/// file, the element and the fix; nothing is written.
#[test]
fn bad_model_files_exit_2_with_file_element_and_fix() {
    let dir = std::env::temp_dir().join(format!("legfeas-badmodels-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let hyq = shipped("hyq").1;
    let cases: Vec<(&str, String, Option<&str>, &[&str])> = vec![
        (
            "missing.urdf",
            hyq.replace("<parent link=\"trunk\"/>", "<parent link=\"trunc\"/>"),
            None,
            &["missing.urdf", "joint \"lf_haa_joint\"", "\"trunc\" that does not exist"],
        ),
        (
            "loop.urdf",
            hyq.replacen(
                "<link name=\"base_link\">",
                "<joint name=\"loop\" type=\"fixed\"><parent link=\"lf_foot\"/><child link=\"base_link\"/></joint><link name=\"base_link\">",
                1,
            ),
            None,
            &["loop.urdf", "one tree", "0 root links"],
        ),
        (
            "nan.urdf",
            hyq.replacen("<origin rpy=\"0 0 0\" xyz=\"0 0 0\"/>", "<origin rpy=\"0 0 0\" xyz=\"0 nan 0\"/>", 1),
            None,
            &["nan.urdf:", "origin xyz", "fix the URDF"],
        ),
        (
            "hyq.urdf",
            hyq.clone(),
            Some("<robot name='r'><group name='g'><joint name='lf_knee'/></group><end_effector name='e' parent_link='lf_foot' group='g'/></robot>"),
            &["bad.srdf", "group.g", "\"lf_knee\"", "Fix the group's joint names"],
        ),
        (
            "kf.xml",
            "<mujoco><worldbody><body name='a'><freejoint/><inertial pos='0 0 0' mass='1'/><body name='b'><joint name='j'/><inertial pos='0 0 0' mass='1'/><body name='c'><joint name='k'/><inertial pos='0 0 0' mass='1'/></body></body></body></worldbody><keyframe><key name='home' qpos='0 0 0'/></keyframe></mujoco>".into(),
            None,
            &["kf.xml", "keyframe.key.home", "fix the keyframe"],
        ),
    ];
    for (file, text, srdf, want) in cases {
        let path = dir.join(file);
        std::fs::write(&path, &text).unwrap();
        let mut cmd = std::process::Command::new(env!("CARGO_BIN_EXE_legfeas"));
        cmd.args(["model", "import"])
            .arg(&path)
            .arg("--out")
            .arg(dir.join("out"));
        if let Some(s) = srdf {
            std::fs::write(dir.join("bad.srdf"), s).unwrap();
            cmd.arg("--srdf").arg(dir.join("bad.srdf"));
        }
        let o = cmd.output().unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{file}: {err}");
        for w in want {
            assert!(err.contains(w), "{file}: {err} lacks {w}");
        }
        assert_eq!(err.lines().count(), 1, "{err}");
    }
    assert!(!dir.join("out").exists());
    std::fs::remove_dir_all(&dir).unwrap();
}
