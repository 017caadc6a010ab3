//! `legfeas model import` and `legfeas model show`: a robot description (URDF, with or
//! without an SRDF) into a model folder that works wherever a shipped model does, and the
//! summary that checks it (limbs, joints with limits and classes, mass, CoM, the default
//! pose's feet, and the standing feasible region).

use super::Error;
use crate::analysis::ModelSource;
use crate::feasibility::{compute_region, RegionConfig, RegionKind, RegionStatus, RegionWorkspace};
use crate::io::{read_text, FileModels};
use crate::robot::import::{import, ImportOptions, Imported};
use crate::robot::kinematics::{limb_kinematics, whole_body_com};
use crate::robot::srdf::Srdf;
use crate::robot::stance::{build_stance, ModelStanceSpec, StanceOutcome};
use crate::robot::{read_description, ModelDescription, ModelError, Overrides, RobotModel};
use nalgebra::Vector3;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// What `legfeas model import` is asked.
#[derive(Clone, Debug)]
pub struct ImportRequest {
    /// The URDF or MJCF file.
    pub description: PathBuf,
    pub srdf: Option<PathBuf>,
    /// The model name (default: the URDF's robot name).
    pub name: Option<String>,
    /// The folder the model folder goes in.
    pub out: PathBuf,
}

/// What an import did: the folder written, the decisions and the model they build.
#[derive(Debug)]
pub struct ImportReport {
    pub folder: PathBuf,
    pub imported: Imported,
    pub model: RobotModel,
    pub sources: String,
}

fn file_name(p: &Path) -> Result<String, Error> {
    p.file_name()
        .and_then(|s| s.to_str())
        .filter(|s| !s.is_empty())
        .map(str::to_string)
        .ok_or_else(|| Error::Usage(format!("{}: not a file name", p.display())))
}

/// A name usable as a folder and a model name: letters, digits, `_` and `-`, 1 to 64.
fn check_name(name: &str, what: &str) -> Result<(), Error> {
    let ok = !name.is_empty()
        && name.len() <= 64
        && name
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-');
    if ok {
        Ok(())
    } else {
        Err(Error::Usage(format!(
            "{what} \"{}\": use 1 to 64 letters, digits, _ or -",
            crate::bounds::echo(name)
        )))
    }
}

/// An import decided in memory: the model description it builds, the files a model folder
/// holds (the files read and `model.toml`), and what the import decided.
#[derive(Debug)]
pub struct Decided {
    pub name: String,
    pub description: ModelDescription,
    /// `(file name, text)`: the description, `model.toml`, the SRDF, the includes.
    pub files: Vec<(String, String)>,
    pub imported: Imported,
    pub model: RobotModel,
    pub sources: String,
}

/// Imports a robot: reads the description (URDF or MJCF, with an MJCF's includes) and the
/// SRDF, decides the sidecar, checks that it builds, and writes `out/NAME/` (the files read
/// and `model.toml`) — never over an existing one.
pub fn import_model(req: &ImportRequest) -> Result<ImportReport, Error> {
    let d = decide_import(req)?;
    let files: Vec<(&str, &[u8])> = d
        .files
        .iter()
        .map(|(f, t)| (f.as_str(), t.as_bytes()))
        .collect();
    let folder = crate::io::write_new_folder(&req.out, &d.name, &files)?;
    Ok(ImportReport {
        folder,
        imported: d.imported,
        model: d.model,
        sources: d.sources,
    })
}

/// The reading and deciding half of [`import_model`] (`req.out` is not used): nothing is
/// written. The Python package loads a bare URDF or MJCF this way.
pub fn decide_import(req: &ImportRequest) -> Result<Decided, Error> {
    let desc_shown = req.description.display().to_string();
    let desc_text = read_text(&req.description, "robot description")?;
    let desc_file = file_name(&req.description)?;
    let dir = req.description.parent().unwrap_or(Path::new("."));
    // Every included file, by its path relative to the description, to be copied along.
    let included = std::cell::RefCell::new(Vec::<(String, String)>::new());
    let reader = crate::io::includes_in(dir);
    let include = |f: &str| {
        let r = reader(f)?;
        included.borrow_mut().push((f.to_string(), r.1.clone()));
        Ok(r)
    };
    let described = read_description(&desc_text, &desc_shown, &desc_shown, &include)?;
    let (srdf, srdf_text, srdf_file) = match &req.srdf {
        Some(p) => {
            let text = read_text(p, "SRDF")?;
            let shown = p.display().to_string();
            let s = Srdf::parse(&text, &shown)?;
            (Some(s), Some(text), Some(file_name(p)?))
        }
        None => (None, None, None),
    };
    let name = match &req.name {
        Some(n) => n.clone(),
        None => described.name.clone(),
    };
    check_name(
        &name,
        if req.name.is_some() {
            "--name"
        } else {
            "the description's robot name (give --name)"
        },
    )?;
    let mut names: Vec<&str> = vec![desc_file.as_str(), "model.toml"];
    names.extend(srdf_file.as_deref());
    let included = included.into_inner();
    names.extend(included.iter().map(|(f, _)| f.as_str()));
    let distinct: std::collections::BTreeSet<&str> = names.iter().copied().collect();
    if distinct.len() != names.len() {
        return Err(Error::Usage(format!(
            "{desc_file}: the description, its includes, the SRDF and model.toml need different file names"
        )));
    }
    let shown_srdf = req.srdf.as_ref().map(|p| p.display().to_string());
    let mut imported = import(
        &described.tree,
        srdf.as_ref(),
        &ImportOptions {
            name: &name,
            urdf: &desc_file,
            srdf_file: shown_srdf.as_deref(),
            keyframe: described.keyframe.as_ref(),
        },
        &desc_shown,
    )?;
    imported.notes.splice(0..0, described.notes.iter().cloned());
    let sources = match &req.srdf {
        Some(s) => format!("{} with {}", req.description.display(), s.display()),
        None => format!("{} (no SRDF: limbs detected)", req.description.display()),
    };
    let sidecar_text = sidecar_toml(&imported, &sources)?;
    // The sidecar must build as written, before anything is written.
    let included_map: std::collections::BTreeMap<String, String> =
        included.iter().cloned().collect();
    let again = |f: &str| {
        included_map
            .get(f)
            .map(|t| (f.to_string(), t.clone()))
            .ok_or_else(|| ModelError::new(f, "include", "not read at import"))
    };
    let desc = ModelDescription::parse_with(&sidecar_text, &desc_text, "model.toml", &again)
        .map_err(|e| Error::Usage(format!("the imported model does not build ({e}); this is a bug of the import, or the description needs a hand-written model.toml")))?;
    let model = desc.build(&Overrides::default())?;
    let mut files = vec![
        (desc_file, desc_text),
        ("model.toml".to_string(), sidecar_text),
    ];
    if let (Some(f), Some(t)) = (srdf_file, srdf_text) {
        files.push((f, t));
    }
    files.extend(included);
    Ok(Decided {
        name,
        description: desc,
        files,
        imported,
        model,
        sources,
    })
}

/// The sidecar as TOML, headed by what was imported and every note.
fn sidecar_toml(imported: &Imported, sources: &str) -> Result<String, Error> {
    let body = toml::to_string(&imported.sidecar)
        .map_err(|e| Error::Usage(format!("cannot write the sidecar: {e}")))?;
    let mut s = format!("# Imported by `legfeas model import` from {sources}.\n");
    for n in &imported.notes {
        let _ = writeln!(s, "# Note: {n}");
    }
    for (j, f) in &imported.flags {
        let _ = writeln!(s, "# Check: {j}: {f}");
    }
    s.push('\n');
    s.push_str(&body);
    Ok(s)
}

impl std::fmt::Display for ImportReport {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let m = &self.model;
        writeln!(f, "imported \"{}\" from {}", m.name, self.sources)?;
        writeln!(f, "  trunk  {}", m.trunk_link)?;
        let rows: Vec<[String; 5]> = self
            .imported
            .decisions
            .iter()
            .map(|d| {
                [
                    d.name.clone(),
                    d.foot.clone(),
                    d.joints.join(" "),
                    d.default
                        .iter()
                        .map(|q| format!("{q:.3}"))
                        .collect::<Vec<_>>()
                        .join(" "),
                    d.source.clone(),
                ]
            })
            .collect();
        table(
            f,
            &[
                "limb",
                "foot",
                "joints (trunk → foot)",
                "default (rad)",
                "from",
            ],
            &rows,
        )?;
        if !m.joint_classes.is_empty() {
            writeln!(f, "  joint classes (for overrides):")?;
            for (c, js) in &m.joint_classes {
                writeln!(f, "    {c:<10} {}", js.join(" "))?;
            }
        }
        writeln!(f, "  torque limits: {}", m.torque_source)?;
        for n in &self.imported.notes {
            writeln!(f, "  note: {n}")?;
        }
        for (j, what) in &self.imported.flags {
            writeln!(f, "  check: {j}: {what}")?;
        }
        writeln!(f, "wrote {}", self.folder.display())?;
        write!(
            f,
            "check it: legfeas model show {}  (the feet at the default pose, the standing region)",
            self.folder.display()
        )
    }
}

/// Left-aligned columns, two spaces apart, indented two.
fn table<const N: usize>(
    f: &mut std::fmt::Formatter<'_>,
    head: &[&str; N],
    rows: &[[String; N]],
) -> std::fmt::Result {
    let mut w: Vec<usize> = head.iter().map(|h| h.chars().count()).collect();
    for r in rows {
        for (k, c) in r.iter().enumerate() {
            w[k] = w[k].max(c.chars().count());
        }
    }
    let line = |f: &mut std::fmt::Formatter<'_>, cells: Vec<&str>| {
        let mut s = String::from(" ");
        for (k, c) in cells.iter().enumerate() {
            let pad = w[k] - c.chars().count();
            s.push(' ');
            s.push_str(c);
            if k + 1 < cells.len() {
                s.push_str(&" ".repeat(pad + 1));
            }
        }
        writeln!(f, "{s}")
    };
    line(f, head.to_vec())?;
    for r in rows {
        line(f, r.iter().map(String::as_str).collect())?;
    }
    Ok(())
}

/// The standing check of `legfeas model show`.
#[derive(Clone, Debug, PartialEq)]
pub struct Standing {
    /// Trunk height (m) that puts the lowest default foot on the ground.
    pub height: f64,
    /// The limbs in contact: those whose default foot is within 3 cm of the lowest.
    pub legs: Vec<String>,
    /// `ok`, … or `ik_unreachable` / `ik_joint_limit`.
    pub status: String,
    pub area: Option<f64>,
    pub margin: Option<f64>,
}

/// What `legfeas model show` prints.
#[derive(Clone, Debug)]
pub struct ModelSummary {
    pub model: RobotModel,
    pub source: String,
    pub mass: f64,
    /// Whole-body CoM at the default pose, trunk frame.
    pub com: [f64; 3],
    /// Per limb, the default pose's foot, trunk frame.
    pub feet: Vec<[f64; 3]>,
    pub standing: Standing,
}

/// Loads a model (shipped name, folder or `model.toml`) and summarises it, with the
/// feasible region of standing on the feet that are lowest at the default pose (μ 0.7,
/// flat ground, trunk level).
pub fn show_model(name: &str) -> Result<ModelSummary, Error> {
    let models = FileModels {
        base: PathBuf::new(),
    };
    let model = models
        .load(name, &Overrides::default())
        .map_err(|error| Error::Problem {
            file: name.to_string(),
            error,
        })?;
    let q: Vec<Vec<f64>> = model.limbs.iter().map(|l| l.default.clone()).collect();
    let (mass, com) = whole_body_com(&model, &q, &[]);
    let g = Vector3::new(0.0, 0.0, -crate::math::STANDARD_GRAVITY);
    let feet: Vec<[f64; 3]> = model
        .limbs
        .iter()
        .zip(&q)
        .map(|(l, q)| limb_kinematics(l, q, &g).foot)
        .collect();
    let lowest = feet.iter().map(|p| p[2]).fold(f64::INFINITY, f64::min);
    let height = -lowest;
    let stance: Vec<usize> = (0..feet.len())
        .filter(|&i| feet[i][2] <= lowest + 0.03)
        .collect();
    let spec = ModelStanceSpec::flat(
        [0.0, 0.0, height],
        stance.iter().map(|&i| (i, [feet[i][0], feet[i][1], 0.0])),
        0.7,
    );
    let legs = stance
        .iter()
        .map(|&i| model.limbs[i].name.clone())
        .collect();
    let standing = match build_stance(&model, &spec) {
        StanceOutcome::Ready(ms) => {
            let mut ws = RegionWorkspace::new();
            let r = compute_region(
                &ms.stance,
                RegionKind::Feasible,
                &RegionConfig::default(),
                &mut ws,
            );
            let ok = r.status != RegionStatus::Empty;
            Standing {
                height,
                legs,
                status: r.status.name().into(),
                area: (ok && r.area.is_finite()).then_some(r.area),
                margin: r
                    .polygon
                    .signed_distance([ms.com[0], ms.com[1]])
                    .filter(|_| ok),
            }
        }
        StanceOutcome::IkFailed { ik, .. } => Standing {
            height,
            legs,
            status: if ik
                .iter()
                .any(|k| matches!(k.status, crate::robot::IkStatus::Unreachable { .. }))
            {
                "ik_unreachable".into()
            } else {
                "ik_joint_limit".into()
            },
            area: None,
            margin: None,
        },
    };
    Ok(ModelSummary {
        source: name.to_string(),
        mass,
        com: [com.x, com.y, com.z],
        feet,
        standing,
        model,
    })
}

impl std::fmt::Display for ModelSummary {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let m = &self.model;
        writeln!(f, "model \"{}\" ({})", m.name, self.source)?;
        writeln!(
            f,
            "  trunk        {} ({:.3} kg)",
            m.trunk_link, m.trunk_mass
        )?;
        writeln!(f, "  mass         {:.3} kg", self.mass)?;
        writeln!(
            f,
            "  CoM          ({:.4}, {:.4}, {:.4}) m, trunk frame, default pose",
            self.com[0], self.com[1], self.com[2]
        )?;
        writeln!(f, "  torque limits: {}", m.torque_source)?;
        let rows: Vec<[String; 4]> = m
            .limbs
            .iter()
            .zip(&self.feet)
            .map(|(l, p)| {
                [
                    l.name.clone(),
                    l.foot_link.clone(),
                    l.joints.len().to_string(),
                    format!("({:.4}, {:.4}, {:.4})", p[0], p[1], p[2]),
                ]
            })
            .collect();
        table(
            f,
            &["limb", "foot", "joints", "default foot (m, trunk frame)"],
            &rows,
        )?;
        let class_of = |j: &str| -> String {
            m.joint_classes
                .iter()
                .filter(|(_, js)| js.iter().any(|x| x == j))
                .map(|(c, _)| c.as_str())
                .collect::<Vec<_>>()
                .join(",")
        };
        let rows: Vec<[String; 7]> = m
            .limbs
            .iter()
            .flat_map(|l| l.joints.iter().zip(&l.default).map(move |(j, q)| (l, j, q)))
            .map(|(l, j, q)| {
                let unit = if j.kind == crate::robot::model::JointKind::Prismatic {
                    "m"
                } else {
                    "rad"
                };
                [
                    l.name.clone(),
                    j.name.clone(),
                    class_of(&j.name),
                    format!("[{}, {}] {unit}", j.lower, j.upper),
                    format!("{q:.3}"),
                    format!("{}", j.torque_min),
                    format!("{}", j.torque_max),
                ]
            })
            .collect();
        table(
            f,
            &[
                "limb", "joint", "class", "range", "default", "τ min", "τ max",
            ],
            &rows,
        )?;
        let s = &self.standing;
        write!(
            f,
            "  standing     on {} at trunk height {:.3} m (μ 0.7, flat): feasible region {}",
            s.legs.join(", "),
            s.height,
            s.status
        )?;
        if let Some(a) = s.area {
            write!(f, ", area {a:.4} m²")?;
        }
        if let Some(d) = s.margin {
            write!(f, ", CoM margin {d:.4} m")?;
        }
        Ok(())
    }
}
