//! The host side: finding, opening and checking plugins, and calling them.
//!
//! A plugin named `NAME` is the file `libperi_NAME.so` (`peri_NAME.dll`,
//! `libperi_NAME.dylib`), searched for in order: the extra directories the caller gives
//! (the deck's own), each absolute directory of `PERI_PLUGIN_PATH` (`:`-separated;
//! relative entries are ignored, so the working directory is never searched unasked), the
//! directory of the running program, and `target/release` and `target/debug` beside it. A
//! path (anything with a `/` or the library suffix) is used as given.
//!
//! Loading a library runs its code: a plugin is trusted as a build script is. A library
//! that every user may write (or that sits in a folder every user may write, without the
//! sticky bit) is refused before it is loaded.
//!
//! Opening checks, in order, each with its own message: the file is a shared library;
//! it exports `peri_plugin_v1` (or else which other version it exports); its descriptor
//! says ABI version 1 or 2 and is at least as large as that version's; its kind is known
//! and its functions are there. A v1 descriptor is read as far as v1 goes: the plugin is
//! a bond-based law without an energy call. Libraries are leaked on purpose: never unloaded, so nothing a
//! plugin handed out can dangle.

use std::ffi::{c_char, c_void, CStr};
use std::fmt;
use std::path::{Path, PathBuf};
use std::sync::Arc;

use crate::abi::{self, Descriptor, FatigueCall, MaterialCall, Message, NodeEnergy};
use crate::{ABI_VERSION, ENTRY_SYMBOL};

/// Why a plugin could not be used: always names the file (or the name searched for).
#[derive(Debug, Clone, PartialEq)]
pub struct PluginError {
    /// The file, or the name looked for.
    pub what: String,
    /// What went wrong, with the fix.
    pub why: String,
}

impl fmt::Display for PluginError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "plugin {}: {}", self.what, self.why)
    }
}

impl std::error::Error for PluginError {}

fn err(what: impl fmt::Display, why: impl Into<String>) -> PluginError {
    PluginError {
        what: what.to_string(),
        why: why.into(),
    }
}

/// What kind of model a plugin provides.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Kind {
    /// A bond law.
    Material,
    /// A fatigue law.
    Fatigue,
}

/// A parameter as the host reads it.
#[derive(Debug, Clone, PartialEq)]
pub struct ParamInfo {
    /// Name.
    pub name: String,
    /// SI unit, as a deck writes it (`1` for a plain number).
    pub unit: String,
    /// Description.
    pub doc: String,
    /// Default, `None` when required.
    pub default: Option<f64>,
}

/// An opened, checked plugin library.
#[derive(Debug)]
pub struct Plugin {
    /// The file.
    pub path: PathBuf,
    /// Model name.
    pub name: String,
    /// Plugin version.
    pub version: String,
    /// Description.
    pub doc: String,
    /// Kind.
    pub kind: Kind,
    /// Parameters, in the order `create` takes them.
    pub params: Vec<ParamInfo>,
    /// State values per bond (materials).
    pub state_slots: usize,
    /// State values per node (v2 state-based materials; 0 for the others).
    pub node_slots: usize,
    /// The ABI version its descriptor says (1 or 2).
    pub abi_version: u32,
    /// Its descriptor, read to its version's size (later fields empty).
    descriptor: Descriptor,
}

// SAFETY: a plugin's descriptor is static and immutable in a library that is never
// unloaded; reading it from any thread is safe, and its functions follow the ABI's
// thread rules (see `abi`).
unsafe impl Send for Plugin {}
// SAFETY: as above.
unsafe impl Sync for Plugin {}

/// The library file name of plugin `name` on this platform.
pub fn file_name(name: &str) -> String {
    format!(
        "{}peri_{name}{}",
        std::env::consts::DLL_PREFIX,
        std::env::consts::DLL_SUFFIX
    )
}

/// The directories searched for plugins, `extra` first.
pub fn search_path(extra: &[PathBuf]) -> Vec<PathBuf> {
    let mut dirs: Vec<PathBuf> = extra.to_vec();
    // Only absolute entries: an empty or relative one would search wherever peri is
    // started, and the working directory is never searched unasked.
    if let Some(p) = std::env::var_os("PERI_PLUGIN_PATH") {
        dirs.extend(std::env::split_paths(&p).filter(|d| d.is_absolute()));
    }
    if let Some(exe_dir) = std::env::current_exe()
        .ok()
        .and_then(|e| e.parent().map(Path::to_owned))
    {
        // A test or bench binary lives in target/PROFILE/deps, peri in target/PROFILE;
        // plugins built in the same workspace sit in target/PROFILE.
        let profile_dir = if exe_dir.ends_with("deps") {
            exe_dir
                .parent()
                .map(Path::to_owned)
                .unwrap_or(exe_dir.clone())
        } else {
            exe_dir.clone()
        };
        dirs.push(profile_dir.clone());
        if let Some(target) = profile_dir.parent() {
            for profile in ["release", "debug"] {
                dirs.push(target.join(profile));
            }
        }
    }
    let mut seen = std::collections::HashSet::new();
    dirs.retain(|d| seen.insert(d.clone()));
    dirs
}

/// Finds plugin `name_or_path`: a path (with a separator or the library suffix) as given
/// (relative to `base`), a name along [`search_path`].
pub fn find(name_or_path: &str, base: &Path, extra: &[PathBuf]) -> Result<PathBuf, PluginError> {
    let looks_like_path = name_or_path.contains('/')
        || name_or_path.contains('\\')
        || name_or_path.ends_with(std::env::consts::DLL_SUFFIX);
    if looks_like_path {
        let p = base.join(name_or_path);
        return if p.is_file() {
            Ok(p)
        } else {
            Err(err(
                p.display(),
                "no such file; check the path (relative paths start at the deck's directory)",
            ))
        };
    }
    let file = file_name(name_or_path);
    let dirs = search_path(extra);
    let relative: Vec<String> = std::env::var_os("PERI_PLUGIN_PATH")
        .map(|p| {
            std::env::split_paths(&p)
                .filter(|d| !d.is_absolute())
                .map(|d| format!("`{}`", d.display()))
                .collect()
        })
        .unwrap_or_default();
    let ignored = if relative.is_empty() {
        String::new()
    } else {
        format!(
            " (PERI_PLUGIN_PATH's relative entries {} are ignored: give absolute folders)",
            relative.join(", ")
        )
    };
    dirs.iter()
        .map(|d| d.join(&file))
        .find(|p| p.is_file())
        .ok_or_else(|| {
            err(
                format!("`{name_or_path}`"),
                format!(
                    "{file} is not in any of {}{ignored}; build it (`cargo build --release -p peri-{name_or_path}` in the workspace) or add its directory to PERI_PLUGIN_PATH",
                    dirs.iter().map(|d| d.display().to_string()).collect::<Vec<_>>().join(", ")
                ),
            )
        })
}

/// Every plugin found along [`search_path`], opened and checked (or why not).
pub fn discover(extra: &[PathBuf]) -> Vec<Result<Plugin, PluginError>> {
    let (prefix, suffix) = (
        format!("{}peri_", std::env::consts::DLL_PREFIX),
        std::env::consts::DLL_SUFFIX,
    );
    let mut seen = std::collections::BTreeSet::new();
    let mut out = Vec::new();
    for d in search_path(extra) {
        let Ok(entries) = std::fs::read_dir(&d) else {
            continue;
        };
        let mut files: Vec<PathBuf> = entries
            .filter_map(|e| e.ok().map(|e| e.path()))
            .filter(|p| {
                p.file_name()
                    .and_then(|n| n.to_str())
                    .is_some_and(|n| n.starts_with(&prefix) && n.ends_with(suffix))
            })
            .collect();
        files.sort();
        for f in files {
            let name = f.file_name().map(|n| n.to_owned());
            if seen.insert(name) {
                out.push(open(&f));
            }
        }
    }
    out
}

/// The longest name a plugin or parameter may have [bytes].
const LONGEST_NAME: usize = 64;
/// The longest version or description text read from a descriptor [bytes].
const LONGEST_TEXT: usize = 4096;
/// The most parameters a plugin may declare.
const MOST_PARAMS: usize = 64;
/// The most state values per bond (or per node) a material plugin may declare.
const MOST_STATE_SLOTS: usize = 64;

/// The string at `p`, read up to its NUL but never more than `limit` bytes: `Err` when
/// it is null, longer, or not UTF-8 (`what` names it).
///
/// # Safety
/// `p` must be null or point to readable bytes up to a NUL or `limit` bytes, whichever
/// comes first.
unsafe fn text(p: *const c_char, limit: usize, what: &str) -> Result<String, String> {
    if p.is_null() {
        return Err(format!("its {what} is a null pointer"));
    }
    let mut bytes = Vec::new();
    loop {
        // SAFETY: per the contract above, every byte up to the NUL or `limit` is readable.
        let b = unsafe { *p.add(bytes.len()) } as u8;
        if b == 0 {
            break;
        }
        if bytes.len() == limit {
            return Err(format!(
                "its {what} is longer than {limit} bytes (or not NUL-terminated)"
            ));
        }
        bytes.push(b);
    }
    String::from_utf8(bytes).map_err(|_| format!("its {what} is not UTF-8"))
}

/// Whether `s` is a name a deck can write: a letter or `_`, then letters, digits, `_`
/// (and `-` where `dash`), at most [`LONGEST_NAME`] bytes.
fn is_name(s: &str, dash: bool) -> bool {
    let mut c = s.chars();
    c.next()
        .is_some_and(|f| f.is_ascii_alphabetic() || f == '_')
        && c.all(|ch| ch.is_ascii_alphanumeric() || ch == '_' || (dash && ch == '-'))
        && s.len() <= LONGEST_NAME
}

/// What a descriptor says, read and checked: everything of a [`Plugin`] but its file.
#[derive(Debug, Clone, PartialEq)]
pub struct Description {
    /// Model name.
    pub name: String,
    /// Plugin version.
    pub version: String,
    /// Description.
    pub doc: String,
    /// Kind.
    pub kind: Kind,
    /// Parameters, in the order `create` takes them.
    pub params: Vec<ParamInfo>,
    /// State values per bond (materials).
    pub state_slots: usize,
    /// State values per node (materials with a node pass).
    pub node_slots: usize,
}

/// Reads and checks a descriptor whose ABI version and size are right: its kind has its
/// function; its name and every parameter name are names a deck can write (parameter
/// names unique), its texts bounded UTF-8, its defaults numbers (not NaN), its counts bounded. The
/// error says what is wrong, for the plugin's author.
///
/// # Safety
/// `d.params` must hold `d.n_params` readable entries when `d.n_params` is at most 64,
/// and every string pointer must be null or readable up to its NUL or 4 KiB.
pub unsafe fn read_descriptor(d: &Descriptor) -> Result<Description, String> {
    let kind = match (d.kind, d.material.is_some(), d.fatigue.is_some()) {
        (abi::KIND_MATERIAL, true, _) => Kind::Material,
        (abi::KIND_FATIGUE, _, true) => Kind::Fatigue,
        (k, _, _) => {
            return Err(format!(
                "its descriptor has kind {k} without the matching function"
            ))
        }
    };
    // SAFETY: per the contract above.
    let name = unsafe { text(d.name, LONGEST_NAME, "name") }?;
    if !is_name(&name, true) {
        return Err(format!("its name `{}` is not a name a deck can write (a letter, then letters, digits, `_` or `-`, at most {LONGEST_NAME} bytes)", name.escape_debug()));
    }
    // SAFETY: per the contract above.
    let (version, doc) = unsafe {
        (
            text(d.version, LONGEST_TEXT, "version")?,
            text(d.doc, LONGEST_TEXT, "description")?,
        )
    };
    if d.n_params > MOST_PARAMS {
        return Err(format!(
            "it declares {} parameters, more than the {MOST_PARAMS} a plugin may have",
            d.n_params
        ));
    }
    if d.n_params > 0 && d.params.is_null() {
        return Err(format!(
            "it declares {} parameters but gives no table of them",
            d.n_params
        ));
    }
    if kind == Kind::Material && d.state_slots > MOST_STATE_SLOTS {
        return Err(format!("it declares {} state values per bond, more than the {MOST_STATE_SLOTS} a plugin may have", d.state_slots));
    }
    let node_slots = if kind == Kind::Material {
        d.node_slots
    } else {
        0
    };
    if node_slots > MOST_STATE_SLOTS {
        return Err(format!("it declares {node_slots} state values per node, more than the {MOST_STATE_SLOTS} a plugin may have"));
    }
    if node_slots > 0 && d.node.is_none() {
        return Err(format!(
            "it declares {node_slots} state values per node but no node pass to set them"
        ));
    }
    let mut params: Vec<ParamInfo> = Vec::with_capacity(d.n_params);
    for k in 0..d.n_params {
        // SAFETY: `params` holds `n_params` entries (checked non-null and bounded above).
        let p = unsafe { &*d.params.add(k) };
        let what = |w: &str| format!("parameter {}'s {w}", k + 1);
        // SAFETY: per the contract above.
        let (name, unit, pdoc) = unsafe {
            (
                text(p.name, LONGEST_NAME, &what("name"))?,
                text(p.unit, LONGEST_NAME, &what("unit"))?,
                text(p.doc, LONGEST_TEXT, &what("description"))?,
            )
        };
        if !is_name(&name, false) {
            return Err(format!("its parameter {} is called `{}`, not a name a deck can write (a letter, then letters, digits or `_`, at most {LONGEST_NAME} bytes)", k + 1, name.escape_debug()));
        }
        if params.iter().any(|q| q.name == name) {
            return Err(format!("it declares the parameter `{name}` twice"));
        }
        if unit.trim().is_empty() {
            return Err(format!(
                "its parameter `{name}` has no unit (write `1` for a plain number)"
            ));
        }
        let default = match p.required {
            0 if !p.default.is_nan() => Some(p.default),
            0 => {
                return Err(format!(
                    "its parameter `{name}` has the default NaN, not a number"
                ))
            }
            1 => None,
            r => {
                return Err(format!(
                    "its parameter `{name}` has `required` = {r}, not 0 or 1"
                ))
            }
        };
        params.push(ParamInfo {
            name,
            unit,
            doc: pdoc,
            default,
        });
    }
    Ok(Description {
        name,
        version,
        doc,
        kind,
        params,
        state_slots: if kind == Kind::Material {
            d.state_slots
        } else {
            0
        },
        node_slots,
    })
}

/// Why the library at `path` must not be loaded although it exists: it, or a folder
/// that holds it without the sticky bit, is writable by every user, so anyone on the
/// machine could change the code peri would run.
#[cfg(unix)]
fn untrusted(path: &Path) -> Option<String> {
    use std::os::unix::fs::PermissionsExt;
    let mode = |p: &Path| std::fs::metadata(p).ok().map(|m| m.permissions().mode());
    let file = mode(path)?;
    if file & 0o002 != 0 {
        return Some(format!(
            "it is writable by every user (mode {:o}), so anyone on this machine could change the code peri would run: `chmod o-w {}` if you trust it",
            file & 0o7777,
            path.display()
        ));
    }
    let dir = std::fs::canonicalize(path).ok()?.parent()?.to_owned();
    let d = mode(&dir)?;
    (d & 0o002 != 0 && d & 0o1000 == 0).then(|| {
        format!(
            "its folder {} is writable by every user, so anyone on this machine could replace it: keep plugins in a folder only you can write",
            dir.display()
        )
    })
}

#[cfg(not(unix))]
fn untrusted(_: &Path) -> Option<String> {
    None
}

/// Opens and checks the plugin library at `path`. A library writable by every user (or
/// in a folder that is, without the sticky bit) is refused before it is loaded: loading
/// runs its code.
pub fn open(path: &Path) -> Result<Plugin, PluginError> {
    let shown = path.display();
    if let Some(why) = untrusted(path) {
        return Err(err(&shown, why));
    }
    // SAFETY: loading a library runs its initialisers; a peri plugin has none beyond
    // Rust's. That is the trust a user extends by naming the file.
    let lib = unsafe { libloading::Library::new(path) }.map_err(|e| {
        err(&shown, format!("cannot be loaded as a shared library ({e}); is it a plugin built with `crate-type = [\"cdylib\"]`?"))
    })?;
    // Never unloaded: leak the handle.
    let lib: &'static libloading::Library = Box::leak(Box::new(lib));
    // SAFETY: the symbol's type is the ABI's entry type by the plugin contract; if the
    // file is not a peri plugin, the symbol is missing and we stop here.
    let entry = match unsafe { lib.get::<abi::EntryFn>(ENTRY_SYMBOL.as_bytes()) } {
        Ok(f) => *f,
        Err(_) => {
            // (Every version so far exports `peri_plugin_v1`; another number is another
            // layout altogether.)
            let other = (2..16).find(|v| {
                let name = format!("peri_plugin_v{v}");
                // SAFETY: only probing whether the symbol exists; it is never called.
                unsafe { lib.get::<*const c_void>(name.as_bytes()) }.is_ok()
            });
            return Err(err(
                &shown,
                match other {
                    Some(v) => format!("built for plugin ABI v{v}'s entry `peri_plugin_v{v}`, but this peri speaks v1 and v{ABI_VERSION} (entry `{ENTRY_SYMBOL}`): rebuild it against this peri's peri-plugin"),
                    None => format!("exports no `{ENTRY_SYMBOL}`: not a peri plugin (export it with `peri_plugin::export_material!(YourType)`)"),
                },
            ));
        }
    };
    // SAFETY: the entry function takes nothing and returns the plugin's static descriptor.
    let d = unsafe { entry() };
    if d.is_null() {
        return Err(err(&shown, "its entry returned no descriptor"));
    }
    // The first two fields are the same in every ABI version: read them before trusting
    // the rest of the layout.
    // SAFETY: every descriptor starts with `abi_version: u32, size: u32`.
    let (version, size) = unsafe { (*(d as *const u32), *(d as *const u32).add(1)) };
    let needed = match version {
        1 => abi::V1_DESCRIPTOR_SIZE,
        ABI_VERSION => std::mem::size_of::<Descriptor>(),
        _ => {
            return Err(err(
                &shown,
                format!("its descriptor says plugin ABI v{version}, but this peri speaks v1 and v{ABI_VERSION}: rebuild it against this peri's peri-plugin"),
            ))
        }
    };
    if (size as usize) < needed {
        return Err(err(
            &shown,
            format!("its descriptor has {size} bytes, fewer than the {needed} of ABI v{version}: rebuild it against this peri's peri-plugin"),
        ));
    }
    // The descriptor as far as its version goes; the fields a later version appended
    // stay empty (0, no function).
    let mut copy = std::mem::MaybeUninit::<Descriptor>::zeroed();
    // SAFETY: the plugin's descriptor has at least `needed` readable bytes (its size,
    // checked above), and the copy as many; every later field of `Descriptor` is an
    // integer or an optional function pointer, for which zero bytes are 0 and `None`.
    let d = unsafe {
        std::ptr::copy_nonoverlapping(d as *const u8, copy.as_mut_ptr() as *mut u8, needed);
        copy.assume_init()
    };
    // SAFETY: the descriptor and what it points to are static in the library, written by
    // `export_material!`/`export_fatigue!` or a C author to the ABI's rules.
    let desc = unsafe { read_descriptor(&d) }.map_err(|why| {
        err(
            &shown,
            format!("{why}: the plugin is broken, ask its author"),
        )
    })?;
    Ok(Plugin {
        path: path.to_owned(),
        name: desc.name,
        version: desc.version,
        doc: desc.doc,
        kind: desc.kind,
        params: desc.params,
        state_slots: desc.state_slots,
        node_slots: desc.node_slots,
        abi_version: version,
        descriptor: d,
    })
}

/// A message buffer for one call; left uninitialised but for its first byte, since it is
/// read only up to the NUL the plugin writes (or that first byte) and calls are many.
struct Buffer([std::mem::MaybeUninit<u8>; 512]);

impl Buffer {
    fn new() -> Self {
        let mut b = Buffer([std::mem::MaybeUninit::uninit(); 512]);
        b.0[0] = std::mem::MaybeUninit::new(0);
        b
    }
    fn message(&mut self) -> Message {
        Message {
            buf: self.0.as_mut_ptr() as *mut c_char,
            cap: self.0.len(),
        }
    }
    fn text(&self) -> String {
        // SAFETY: byte 0 is initialised, and the plugin writes a NUL-terminated string
        // from byte 0 within the buffer, so every byte up to the NUL is initialised.
        unsafe { CStr::from_ptr(self.0.as_ptr() as *const c_char) }
            .to_string_lossy()
            .into_owned()
    }
}

/// Runs one call with a fresh message buffer: `Ok` on [`abi::OK`], else the plugin's
/// message (an error it reported or a panic it caught) with its name and file.
fn invoke(plugin: &Plugin, f: impl FnOnce(*mut Message) -> i32) -> Result<(), String> {
    let mut buf = Buffer::new();
    let mut msg = buf.message();
    match f(&mut msg) {
        abi::OK => Ok(()),
        _ => Err(format!(
            "{} ({}): {}",
            plugin.name,
            plugin.path.display(),
            buf.text()
        )),
    }
}

/// A plugin model made with parameter values.
#[derive(Debug)]
pub struct Instance {
    /// Its plugin.
    pub plugin: Arc<Plugin>,
    ptr: *mut c_void,
}

// SAFETY: the ABI requires instances to be immutable after create and callable from
// several threads at once.
unsafe impl Send for Instance {}
// SAFETY: as above.
unsafe impl Sync for Instance {}

impl Plugin {
    /// Makes an instance from `values` (SI, in `params` order, every one given).
    pub fn create(self: &Arc<Self>, values: &[f64]) -> Result<Instance, String> {
        let mut out: *mut c_void = std::ptr::null_mut();
        invoke(self, |msg| {
            // SAFETY: arrays of the stated lengths; `out` and `msg` valid for the call.
            unsafe { (self.descriptor.create)(values.as_ptr(), values.len(), &mut out, msg) }
        })?;
        if out.is_null() {
            return Err(format!("{}: create returned no instance", self.name));
        }
        Ok(Instance {
            plugin: Arc::clone(self),
            ptr: out,
        })
    }
}

/// The inputs of a material call for one batch of bonds (see [`crate::Bonds`] and
/// [`crate::Family`] for their meaning). In a node call `far` is empty; in a v1
/// plugin's calls `volume`, `node` and `far` go unread.
#[derive(Debug)]
pub struct BondInputs<'a> {
    /// Micromodulus c of the pair [N/m⁶].
    pub micromodulus: f64,
    /// Horizon δ of the pair [m].
    pub horizon: f64,
    /// Each bond's stretch.
    pub stretch: &'a [f64],
    /// Each bond's reference length [m].
    pub length: &'a [f64],
    /// Each bond's far volume β V_j [m³].
    pub volume: &'a [f64],
    /// The far ends' node state, `node_slots` per bond.
    pub far: &'a [f64],
}

impl BondInputs<'_> {
    /// The call for these inputs with `state`, `node` and the outputs; `Err` when an
    /// array's length does not fit the plugin's slots.
    fn call(
        &self,
        p: &Plugin,
        state: *mut f64,
        (state_len, node_len, far_len): (usize, usize, usize),
        node: *mut f64,
        out: (*mut f64, *mut u8),
    ) -> Result<MaterialCall, String> {
        let n = self.stretch.len();
        let fits = self.length.len() == n
            && self.volume.len() == n
            && state_len == n * p.state_slots
            && node_len == p.node_slots
            && (far_len == 0 || far_len == n * p.node_slots);
        if !fits {
            return Err(format!("{}: batch arrays of unequal lengths", p.name));
        }
        Ok(MaterialCall {
            n,
            micromodulus: self.micromodulus,
            horizon: self.horizon,
            stretch: self.stretch.as_ptr(),
            length: self.length.as_ptr(),
            state,
            force: out.0,
            broken: out.1,
            volume: self.volume.as_ptr(),
            node,
            far: self.far.as_ptr(),
        })
    }
}

impl Instance {
    /// Evaluates a material batch: forces and breaks, updating the bonds' `state`, with
    /// `node` the node's state (see [`crate::Bonds`] for the arrays' meaning).
    pub fn forces(
        &self,
        inputs: &BondInputs<'_>,
        state: &mut [f64],
        node: &[f64],
        force: &mut [f64],
        broken: &mut [u8],
    ) -> Result<(), String> {
        let p = &self.plugin;
        if force.len() != inputs.stretch.len() || broken.len() != inputs.stretch.len() {
            return Err(format!("{}: batch arrays of unequal lengths", p.name));
        }
        let lens = (state.len(), node.len(), inputs.far.len());
        let call = inputs.call(
            p,
            state.as_mut_ptr(),
            lens,
            node.as_ptr() as *mut f64,
            (force.as_mut_ptr(), broken.as_mut_ptr()),
        )?;
        let f = p
            .descriptor
            .material
            .ok_or_else(|| format!("{} is not a material", p.name))?;
        // SAFETY: lengths checked above; the arrays are ours and live for the call; a
        // bond call only reads `node`.
        invoke(p, |msg| unsafe { f(self.ptr, &call, msg) })
    }

    /// A node's pass over its family (a state-based law's; nothing for the others):
    /// writes `node`.
    pub fn node(
        &self,
        inputs: &BondInputs<'_>,
        state: &[f64],
        node: &mut [f64],
    ) -> Result<(), String> {
        let p = &self.plugin;
        let Some(f) = p.descriptor.node else {
            return Ok(());
        };
        let lens = (state.len(), node.len(), inputs.far.len());
        let out = (std::ptr::null_mut(), std::ptr::null_mut());
        let call = inputs.call(p, state.as_ptr() as *mut f64, lens, node.as_mut_ptr(), out)?;
        // SAFETY: lengths checked; a node call writes only `node`.
        invoke(p, |msg| unsafe { f(self.ptr, &call, msg) })
    }

    /// A node's energy from its family, or `None` when the law knows none (no energy
    /// call, or one that answers [`abi::UNSUPPORTED`]).
    pub fn energy(
        &self,
        inputs: &BondInputs<'_>,
        state: &[f64],
        node: &[f64],
    ) -> Result<Option<NodeEnergy>, String> {
        let p = &self.plugin;
        let Some(f) = p.descriptor.energy else {
            return Ok(None);
        };
        let lens = (state.len(), node.len(), inputs.far.len());
        let out = (std::ptr::null_mut(), std::ptr::null_mut());
        let ptrs = (state.as_ptr() as *mut f64, node.as_ptr() as *mut f64);
        let call = inputs.call(p, ptrs.0, lens, ptrs.1, out)?;
        let mut e = NodeEnergy::default();
        let mut status = abi::OK;
        let r = invoke(p, |msg| {
            // SAFETY: lengths checked; an energy call reads its inputs and writes `e` only.
            status = unsafe { f(self.ptr, &call, &mut e, msg) };
            if status == abi::UNSUPPORTED {
                abi::OK
            } else {
                status
            }
        });
        r.map(|()| (status == abi::OK).then_some(e))
    }

    /// Whether the law reports energies: asked once, of an empty family.
    pub fn knows_energy(&self) -> bool {
        let none = BondInputs {
            micromodulus: 0.0,
            horizon: 0.0,
            stretch: &[],
            length: &[],
            volume: &[],
            far: &[],
        };
        let node = vec![0.0; self.plugin.node_slots];
        matches!(self.energy(&none, &[], &node), Ok(Some(_)))
    }

    /// Evaluates a fatigue batch at the end of a cycle.
    pub fn cycle(
        &self,
        cycles: f64,
        stretch_max: &[f64],
        stretch_min: &[f64],
        life: &mut [f64],
        broken: &mut [u8],
    ) -> Result<(), String> {
        let n = stretch_max.len();
        if stretch_min.len() != n || life.len() != n || broken.len() != n {
            return Err(format!(
                "{}: batch arrays of unequal lengths",
                self.plugin.name
            ));
        }
        let f = self
            .plugin
            .descriptor
            .fatigue
            .ok_or_else(|| format!("{} is not a fatigue law", self.plugin.name))?;
        let call = FatigueCall {
            n,
            cycles,
            stretch_max: stretch_max.as_ptr(),
            stretch_min: stretch_min.as_ptr(),
            life: life.as_mut_ptr(),
            broken: broken.as_mut_ptr(),
        };
        // SAFETY: lengths checked above.
        invoke(&self.plugin, |msg| unsafe { f(self.ptr, &call, msg) })
    }
}

impl Drop for Instance {
    fn drop(&mut self) {
        // SAFETY: made by this plugin's create, freed once, by the plugin.
        unsafe { (self.plugin.descriptor.destroy)(self.ptr) }
    }
}
