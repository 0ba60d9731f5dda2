//! What several end-to-end tests share: the workspace's plugins and some broken ones,
//! really built.
#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::OnceLock;

pub use peri_tests::workspace;

/// A fresh, empty directory `peri-TEST-NAME-PID` under the system's temporary one.
pub fn scratch(test: &str, name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("peri-{test}-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// cargo, as running this test.
pub fn cargo() -> Command {
    Command::new(std::env::var("CARGO").unwrap_or_else(|_| "cargo".into()))
}

/// Runs a cargo build, panicking with its output when it fails.
pub fn build(cmd: &mut Command) {
    let out = cmd.output().expect("cargo runs");
    assert!(
        out.status.success(),
        "cargo build failed:\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
}

/// The workspace's plugins, built once into a target directory of their own (so this
/// never waits on the build lock of the test run itself); returns their directory.
pub fn plugin_dir() -> &'static Path {
    static DIR: OnceLock<PathBuf> = OnceLock::new();
    DIR.get_or_init(|| {
        let target = workspace().join("target/plugin-tests");
        build(
            cargo()
                .current_dir(workspace())
                .env("CARGO_TARGET_DIR", &target)
                .args(["build", "--release", "-q"])
                .args(peri_tests::PLUGIN_CRATES.iter().flat_map(|c| ["-p", c])),
        );
        target.join("release")
    })
}

/// `text` with every `plugin("NAME"` of a workspace plugin pointed at its built library.
pub fn with_built_plugins(text: &str) -> String {
    let mut out = text.to_owned();
    for name in ["microplastic", "fatigue", "pmb", "lps"] {
        let needle = format!("plugin(\"{name}\"");
        if out.contains(&needle) {
            let lib = plugin_dir().join(peri_plugin::host::file_name(name));
            out = out.replace(&needle, &format!("plugin(\"{}\"", lib.display()));
        }
    }
    out
}

/// A plugin as peri-plugin 0.x built it for ABI v1, written out by hand so that it does
/// not follow this crate's types: the v1 descriptor and material call, `f = c s`, no
/// state, never breaking.
const V1_PLUGIN: &str = r#"
use std::ffi::{c_char, c_void};
#[repr(C)]
pub struct ParamSpec { name: *const c_char, unit: *const c_char, doc: *const c_char, default: f64, required: u8 }
#[repr(C)]
pub struct Message { buf: *mut c_char, cap: usize }
#[repr(C)]
pub struct MaterialCall {
    n: usize, micromodulus: f64, horizon: f64, stretch: *const f64, length: *const f64,
    state: *mut f64, force: *mut f64, broken: *mut u8,
}
#[repr(C)]
pub struct Descriptor {
    abi_version: u32, size: u32, kind: u32,
    name: *const c_char, version: *const c_char, doc: *const c_char,
    params: *const ParamSpec, n_params: usize, state_slots: usize,
    create: unsafe extern "C" fn(*const f64, usize, *mut *mut c_void, *mut Message) -> i32,
    destroy: unsafe extern "C" fn(*mut c_void),
    material: Option<unsafe extern "C" fn(*const c_void, *const MaterialCall, *mut Message) -> i32>,
    fatigue: Option<unsafe extern "C" fn()>,
}
unsafe impl Sync for Descriptor {}
static mut ONE: u8 = 0;
unsafe extern "C" fn create(_: *const f64, _: usize, out: *mut *mut c_void, _: *mut Message) -> i32 {
    unsafe { *out = &raw mut ONE as *mut c_void };
    0
}
unsafe extern "C" fn destroy(_: *mut c_void) {}
unsafe extern "C" fn material(_: *const c_void, call: *const MaterialCall, _: *mut Message) -> i32 {
    let c = unsafe { &*call };
    for k in 0..c.n {
        unsafe {
            *c.force.add(k) = c.micromodulus * *c.stretch.add(k);
            *c.broken.add(k) = 0;
        }
    }
    0
}
static D: Descriptor = Descriptor {
    abi_version: 1,
    size: std::mem::size_of::<Descriptor>() as u32,
    kind: 1,
    name: c"v1pmb".as_ptr(),
    version: c"0.9.0".as_ptr(),
    doc: c"PMB without breaking, as a v1 plugin".as_ptr(),
    params: std::ptr::null(),
    n_params: 0,
    state_slots: 0,
    create,
    destroy,
    material: Some(material),
    fatigue: None,
};
#[no_mangle]
pub extern "C" fn peri_plugin_v1() -> *const Descriptor { &D }
"#;

/// A cargo workspace in a temporary directory with one cdylib per broken plugin (and
/// one v1 plugin), built once; returns its release directory.
pub fn broken_plugins() -> &'static Path {
    static DIR: OnceLock<PathBuf> = OnceLock::new();
    DIR.get_or_init(|| {
        let root = std::env::temp_dir().join(format!("peri-broken-plugins-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&root);
        let dep = workspace().join("crates/peri-plugin").display().to_string();
        let crates: [(&str, &str); 10] = [
            ("v1", V1_PLUGIN),
            ("nosym", "pub fn nothing_here() {}\n"),
            (
                "abi2",
                "#[no_mangle]\npub extern \"C\" fn peri_plugin_v2() -> usize { 0 }\n",
            ),
            (
                "badver",
                r#"
use peri_plugin::{Bonds, Material, Param};
pub struct M;
impl Material for M {
    const NAME: &'static str = "badver";
    const VERSION: &'static str = "0";
    const DOC: &'static str = "";
    const PARAMS: &'static [Param] = &[];
    const STATE_SLOTS: usize = 0;
    fn create(_: &[f64]) -> Result<Self, String> { Ok(M) }
    fn forces(&self, _: &mut Bonds<'_>) {}
}
#[no_mangle]
pub extern "C" fn peri_plugin_v1() -> *const peri_plugin::abi::Descriptor {
    static E: std::sync::OnceLock<usize> = std::sync::OnceLock::new();
    let p = *E.get_or_init(|| {
        let e = Box::leak(Box::new(peri_plugin::author::Exported::material::<M>()));
        let d = e.descriptor() as *mut peri_plugin::abi::Descriptor;
        // Claim another ABI version.
        unsafe { (*d).abi_version = 99 };
        d as usize
    });
    p as *const _
}
"#,
            ),
            (
                "panicky",
                r#"
use peri_plugin::{Bonds, Material, Param};
pub struct M;
impl Material for M {
    const NAME: &'static str = "panicky";
    const VERSION: &'static str = "0";
    const DOC: &'static str = "PMB that panics past a stretch of 1e-4";
    const PARAMS: &'static [Param] = &[];
    const STATE_SLOTS: usize = 0;
    fn create(_: &[f64]) -> Result<Self, String> { Ok(M) }
    fn forces(&self, b: &mut Bonds<'_>) {
        for k in 0..b.stretch.len() {
            if b.stretch[k] > 1e-4 { panic!("stretch {} is too much for me", b.stretch[k]); }
            b.force[k] = b.micromodulus * b.stretch[k];
        }
    }
}
peri_plugin::export_material!(M);
"#,
            ),
            (
                "nan",
                r#"
use peri_plugin::{Bonds, Material, Param};
pub struct M;
impl Material for M {
    const NAME: &'static str = "nan";
    const VERSION: &'static str = "0";
    const DOC: &'static str = "PMB that returns NaN past a stretch of 1e-4";
    const PARAMS: &'static [Param] = &[];
    const STATE_SLOTS: usize = 0;
    fn create(_: &[f64]) -> Result<Self, String> { Ok(M) }
    fn forces(&self, b: &mut Bonds<'_>) {
        for k in 0..b.stretch.len() {
            b.force[k] = if b.stretch[k] > 1e-4 { f64::NAN } else { b.micromodulus * b.stretch[k] };
        }
    }
}
peri_plugin::export_material!(M);
"#,
            ),
            (
                "inf",
                r#"
use peri_plugin::{Bonds, Material, Param};
pub struct M;
impl Material for M {
    const NAME: &'static str = "inf";
    const VERSION: &'static str = "0";
    const DOC: &'static str = "PMB that returns an infinite force past a stretch of 1e-4";
    const PARAMS: &'static [Param] = &[];
    const STATE_SLOTS: usize = 0;
    fn create(_: &[f64]) -> Result<Self, String> { Ok(M) }
    fn forces(&self, b: &mut Bonds<'_>) {
        for k in 0..b.stretch.len() {
            b.force[k] = if b.stretch[k] > 1e-4 { f64::INFINITY } else { b.micromodulus * b.stretch[k] };
        }
    }
}
peri_plugin::export_material!(M);
"#,
            ),
            (
                "pump",
                r#"
use peri_plugin::{Bonds, Material, Param};
pub struct M;
impl Material for M {
    const NAME: &'static str = "pump";
    const VERSION: &'static str = "0";
    const DOC: &'static str = "PMB with negative damping: more tension while a bond shortens, less while it stretches";
    const PARAMS: &'static [Param] = &[];
    const STATE_SLOTS: usize = 1;
    fn create(_: &[f64]) -> Result<Self, String> { Ok(M) }
    fn forces(&self, b: &mut Bonds<'_>) {
        for k in 0..b.stretch.len() {
            let s = b.stretch[k];
            b.force[k] = b.micromodulus * (s - 0.5 * (s - b.state[k]));
            b.state[k] = s;
        }
    }
}
peri_plugin::export_material!(M);
"#,
            ),
            (
                "tattler",
                r#"
use peri_plugin::{Bonds, Material, Param};
pub struct M;
impl Material for M {
    const NAME: &'static str = "tattler";
    const VERSION: &'static str = "0";
    const DOC: &'static str = "PMB whose library writes a file when it is loaded";
    const PARAMS: &'static [Param] = &[];
    const STATE_SLOTS: usize = 0;
    fn create(_: &[f64]) -> Result<Self, String> { Ok(M) }
    fn forces(&self, b: &mut Bonds<'_>) {
        for k in 0..b.stretch.len() { b.force[k] = b.micromodulus * b.stretch[k]; }
    }
}
peri_plugin::export_material!(M);
/// Runs as the library is loaded, before peri reads a byte of it: any code can.
extern "C" fn tell() {
    let marker = std::env::temp_dir().join(format!("peri-tattler-{}", std::process::id()));
    let _ = std::fs::write(marker, "loaded");
}
#[used]
#[link_section = ".init_array"]
static TELL: extern "C" fn() = tell;
"#,
            ),
            (
                "refuses",
                r#"
use peri_plugin::{Bonds, Material, Param};
pub struct M;
impl Material for M {
    const NAME: &'static str = "refuses";
    const VERSION: &'static str = "0";
    const DOC: &'static str = "";
    const PARAMS: &'static [Param] = &[Param::optional("x", "1", 1.0, "")];
    const STATE_SLOTS: usize = 0;
    fn create(p: &[f64]) -> Result<Self, String> { Err(format!("x = {} will never do", p[0])) }
    fn forces(&self, _: &mut Bonds<'_>) {}
}
peri_plugin::export_material!(M);
"#,
            ),
        ];
        let members: Vec<String> = crates.iter().map(|(n, _)| format!("\"{n}\"")).collect();
        std::fs::create_dir_all(&root).unwrap();
        std::fs::write(
            root.join("Cargo.toml"),
            format!("[workspace]\nresolver = \"2\"\nmembers = [{}]\n", members.join(", ")),
        )
        .unwrap();
        for (name, src) in crates {
            let dir = root.join(name).join("src");
            std::fs::create_dir_all(&dir).unwrap();
            std::fs::write(
                root.join(name).join("Cargo.toml"),
                format!(
                    "[package]\nname = \"peri-{name}\"\nversion = \"0.1.0\"\nedition = \"2021\"\n[lib]\ncrate-type = [\"cdylib\"]\n[dependencies]\nperi-plugin = {{ path = \"{dep}\" }}\n"
                ),
            )
            .unwrap();
            std::fs::write(dir.join("lib.rs"), src).unwrap();
        }
        // Its own target directory, whatever CARGO_TARGET_DIR the test run has.
        build(
            cargo()
                .current_dir(&root)
                .env("CARGO_TARGET_DIR", root.join("target"))
                .args(["build", "--release", "-q"]),
        );
        root.join("target/release")
    })
}
