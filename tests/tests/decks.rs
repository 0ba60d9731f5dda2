//! Decks as fixtures: every `decks/ok/*.peri` parses, checks and builds, and its
//! canonical text is snapshotted; every `decks/err/*.peri` fails with a diagnostic whose
//! rendering is snapshotted; every deck in the repository's `decks/` checks clean.

mod support;

use std::path::Path;

use peri_cli::plugin_host::Host;
use peri_cli::runner::{self, RunOptions};
use peri_core::Simulation;
use peri_deck::{load_str_with, parse, Override};

/// Decks are loaded as `peri` loads them: plugins they name are found and made.
fn load_str(
    source: &str,
    file: &str,
    base: &std::path::Path,
    set: &[Override],
) -> Result<peri_deck::CheckedDeck, peri_deck::DeckError> {
    load_str_with(source, file, base, set, &Host::new())
}

fn file_label(path: &Path) -> String {
    let dir = path
        .parent()
        .and_then(|p| p.file_name())
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    format!("{dir}/{}", path.file_name().unwrap().to_string_lossy())
}

#[test]
fn good_decks_parse_check_and_build() {
    insta::glob!("..", "decks/ok/*.peri", |path| {
        let source = std::fs::read_to_string(path).unwrap();
        let ast =
            parse(&source).unwrap_or_else(|d| panic!("{}", d.render(&file_label(path), &source)));
        // The canonical text parses back to the same canonical text.
        let text = ast.to_string();
        let again = parse(&text).unwrap_or_else(|d| {
            panic!(
                "canonical text does not parse:\n{}",
                d.render("canonical", &text)
            )
        });
        assert_eq!(
            again.to_string(),
            text,
            "canonical text is not a fixed point"
        );
        let checked = load_str(&source, &file_label(path), path.parent().unwrap(), &[])
            .unwrap_or_else(|e| panic!("{}", e.render()));
        let sim = Simulation::new(&checked.scenario, 1).unwrap_or_else(|e| panic!("{e}"));
        let sc = &checked.scenario;
        let summary = format!(
            "materials: {}\nbodies: {}\nnodes: {}\nbond ends: {}\nboundary conditions: {}\npre-cracks: {}\ninterfaces: {}\njoins: {:?}\nperiodic: {:?}\nrun: {:?}\noutputs: {}\n",
            sc.materials.iter().map(|m| m.name.as_str()).collect::<Vec<_>>().join(", "),
            sc.bodies.iter().map(|b| b.name.as_str()).collect::<Vec<_>>().join(", "),
            sim.nodes().n_owned,
            sim.bonds().len(),
            sc.boundary_conditions.len(),
            sc.pre_cracks.len(),
            sc.interfaces.len(),
            sc.joins,
            sc.periodic,
            checked.run,
            checked.outputs.len(),
        );
        insta::assert_snapshot!(format!("## AST\n\n{text}\n## Model\n\n{summary}"));
    });
}

#[test]
fn bad_decks_fail_with_a_diagnostic() {
    insta::glob!("..", "decks/err/*.peri", |path| {
        let source = std::fs::read_to_string(path).unwrap();
        let label = file_label(path);
        // A deck may check clean and still be refused by peri-core (an impactor inside a
        // body): that refusal, pointed back at the deck, is the diagnostic then.
        let err = match load_str(&source, &label, path.parent().unwrap(), &[]) {
            Ok(deck) => match Simulation::new(&deck.scenario, 1) {
                Ok(_) => panic!("{label} should fail"),
                Err(e) => peri_deck::DeckError {
                    file: label.clone(),
                    source: source.clone(),
                    diagnostics: vec![peri_deck::core_error(&e, &deck)],
                },
            },
            Err(e) => e,
        };
        assert!(!err.diagnostics.is_empty());
        for d in &err.diagnostics {
            assert!(
                d.help.is_some(),
                "{label}: every diagnostic says how to fix it: {}",
                d.message
            );
        }
        insta::assert_snapshot!(format!("## Diagnostics\n\n{}", err.render()));
    });
}

/// Every deck in `decks/` checks clean as written, and runs to the end at its coarse
/// settings through the CLI's runner, leaving a finite summary; the decks into which no
/// boundary or impactor reset feeds energy end with no more energy than they began with
/// (2 % for the leapfrog's oscillation and contact), and every energy balance closes.
#[test]
fn every_deck_in_decks_checks_clean_and_runs_coarse() {
    let dir = support::workspace().join("decks");
    let list = peri_tests::coarse_list().unwrap();
    let mut n = 0;
    for entry in std::fs::read_dir(&dir).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().is_none_or(|e| e != "peri") {
            continue;
        }
        n += 1;
        let file = path.file_name().unwrap().to_string_lossy().into_owned();
        let sets: Vec<Override> = list
            .iter()
            .find(|d| d.file == file)
            .unwrap_or_else(|| panic!("decks/coarse.list lacks {file}"))
            .sets
            .iter()
            .map(|s| s.parse().unwrap())
            .collect();
        // Plugin models point at the plugins this test builds.
        let text = support::with_built_plugins(&std::fs::read_to_string(&path).unwrap());
        let label = path.display().to_string();
        let load = |ov: &[Override]| {
            load_str(&text, &label, &dir, ov).unwrap_or_else(|e| panic!("{}", e.render()))
        };
        assert!(!load(&[]).scenario.bodies.is_empty());
        let deck = load(&sets);
        let out = std::env::temp_dir().join(format!(
            "peri-coarse-{}-{}",
            file.trim_end_matches(".peri"),
            std::process::id()
        ));
        let _ = std::fs::remove_dir_all(&out);
        let opt = RunOptions {
            threads: 2,
            quiet: true,
            summary: Some(out.join("summary.json")),
            out_dir: Some(out.clone()),
            ..Default::default()
        };
        runner::run(&deck, &path, &opt).unwrap_or_else(|e| panic!("{file}: {e:?}"));
        let summary: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap())
                .unwrap();
        assert!(summary["steps"].as_u64().unwrap() > 0, "{file}");
        let total = summary["energies"]["total_J"].as_f64().unwrap();
        assert!(total.is_finite(), "{file}: total energy {total}");
        let balance = &summary["balance"];
        let relative = balance["relative_residual"].as_f64().unwrap();
        eprintln!(
            "{file}: energy balance residual {:.3e} J ({:.2} % of initial + work), broken {:.3e} J, covers every bond: {}",
            balance["residual_J"].as_f64().unwrap(),
            100.0 * relative,
            balance["broken_J"].as_f64().unwrap(),
            balance["covers_every_bond"]
        );
        // The balance closes to the step's error: within 1 % on every deck at its coarse
        // settings but the hammer's, whose blows on coarse concrete gain 7.5 % (the
        // penalty contact at the default step; see docs/validation.md), PMB or LPS.
        let bound = if file.starts_with("concrete-") {
            0.1
        } else {
            0.01
        };
        if balance["covers_every_bond"] == true {
            assert!(
                relative.abs() < bound,
                "{file}: the energy balance misses by {relative}"
            );
        }
        if ["charpy.peri", "glass-hertz.peri", "glass-plate.peri"].contains(&file.as_str()) {
            let history = deck
                .outputs
                .iter()
                .find_map(|o| match o {
                    peri_deck::Output::History { to, .. } => Some(out.join(to)),
                    _ => None,
                })
                .expect("a history");
            let e = peri_vtk::read::read_csv(&history)
                .unwrap()
                .column("total_energy_J")
                .expect("a total energy column");
            let (first, last) = (e[0], e[e.len() - 1]);
            assert!(
                last <= 1.02 * first,
                "{file}: energy rose from {first} J to {last} J"
            );
        }
        let _ = std::fs::remove_dir_all(&out);
    }
    assert!(n >= 8, "decks/ holds {n} decks");
}

#[test]
fn set_overrides_a_let_with_units() {
    let src = "let dx = 1 mm\nmaterial m { density = 1000 kg/m^3  bulk_modulus = 1 GPa  unbreakable = true }\n\
               body b { material = m  lattice = cubic(spacing = dx)  horizon = 3 * dx  shape = box(min = (0, 0, 0), max = (6 mm, 6 mm, 6 mm)) }\n\
               run { steps = 1 }\n";
    let base = Path::new(".");
    let plain = load_str(src, "x.peri", base, &[]).unwrap();
    let set = [Override {
        name: "dx".into(),
        value: "2mm".into(),
    }];
    let coarse = load_str(src, "x.peri", base, &set).unwrap();
    assert_eq!(plain.scenario.bodies[0].horizon, 3e-3);
    assert!((coarse.scenario.bodies[0].horizon - 6e-3).abs() < 1e-15);
    let bad = [Override {
        name: "dx".into(),
        value: "2 kg".into(),
    }];
    let e = load_str(src, "x.peri", base, &bad).unwrap_err().render();
    assert!(
        e.contains("--set dx=2 kg (on the command line): the deck's `dx` is a length, this value is a mass"),
        "{e}"
    );
    // Without its unit: refused on the command line's account, once, with the fix; not
    // at every place the variable is used.
    let bare = [Override {
        name: "dx".into(),
        value: "2".into(),
    }];
    let e = load_str(src, "x.peri", base, &bare).unwrap_err();
    assert_eq!(e.diagnostics.len(), 1, "{}", e.render());
    let e = e.render();
    assert!(
        e.contains("this value is a plain number") && e.contains("`--set dx=2mm`"),
        "{e}"
    );
    // A byte-order mark before the deck is no part of it.
    let with_bom = format!("\u{feff}{src}");
    let bom = load_str(&with_bom, "x.peri", base, &[]).unwrap_or_else(|e| panic!("{}", e.render()));
    assert_eq!(bom.scenario.bodies[0].horizon, 3e-3);
    let unknown = [Override {
        name: "dy".into(),
        value: "2 mm".into(),
    }];
    let e = load_str(src, "x.peri", base, &unknown)
        .unwrap_err()
        .render();
    assert!(
        e.contains("--set dy") && e.contains("did you mean `--set dx=…`?"),
        "{e}"
    );
}

#[test]
fn youngs_modulus_and_poisson_ratio_give_the_bulk_modulus_and_pmb_keeps_its_quarter() {
    let deck = |stiffness: &str| {
        format!(
            "material m {{ density = 2200 kg/m^3  {stiffness}  critical_stretch = 1e-3 }}\n\
             body b {{ material = m  lattice = cubic(spacing = 1 mm)  horizon = 3 mm  shape = box(min = (0, 0, 0), max = (6 mm, 6 mm, 6 mm)) }}\n\
             run {{ steps = 1 }}\n"
        )
    };
    let base = Path::new(".");
    let c = |stiffness: &str| {
        let d = load_str(&deck(stiffness), "e.peri", base, &[])
            .unwrap_or_else(|e| panic!("{}", e.render()));
        Simulation::new(&d.scenario, 1).unwrap().pairs()[0].micromodulus
    };
    // K = E/(3(1 − 2ν)) = 22.35 GPa / 1.5 = 14.9 GPa: the same micromodulus 18K/(πδ⁴).
    let (from_e, from_k) = (
        c("youngs_modulus = 22.35 GPa  poisson_ratio = 0.25"),
        c("bulk_modulus = 14.9 GPa"),
    );
    assert!(
        (from_e - from_k).abs() <= 1e-12 * from_k,
        "{from_e} vs {from_k}"
    );
    let refused = |stiffness: &str| {
        load_str(&deck(stiffness), "e.peri", base, &[])
            .unwrap_err()
            .render()
    };
    let e = refused("youngs_modulus = 30 GPa  poisson_ratio = 0.2");
    assert!(
        e.contains("cannot have Poisson's ratio 0.2") && e.contains("fixes Poisson's ratio at 1/4"),
        "{e}"
    );
    let e = refused("youngs_modulus = 30 GPa");
    assert!(e.contains("poisson_ratio"), "{e}");
    let e = refused("youngs_modulus = 30 GPa  poisson_ratio = 0.25  bulk_modulus = 20 GPa");
    assert!(e.contains("give one stiffness"), "{e}");
    let e = refused("bulk_modulus = 20 GPa  poisson_ratio = 0.25");
    assert!(
        e.contains("`poisson_ratio` goes with `youngs_modulus`"),
        "{e}"
    );
}

/// The tensile bar's outputs through the same snapshot users take (`peri snapshot`,
/// `peri_cli::snapshot::take`): summary, history rows and every frame's statistics.
#[test]
fn the_tensile_bar_matches_its_snapshot() {
    let path = support::workspace().join("decks/tensile-bar.peri");
    let snap = peri_cli::snapshot::take(&path, &["dx=2mm".parse().unwrap()])
        .unwrap_or_else(|e| panic!("{e:?}"));
    assert!(snap.frames.len() > 2 && snap.history.len() == peri_cli::snapshot::HISTORY_ROWS);
    insta::assert_yaml_snapshot!(snap);
}
