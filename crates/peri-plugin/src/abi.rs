//! The C ABI, version 2. Every type here is `#[repr(C)]`; every function is
//! `extern "C"`; the host owns every buffer passed in (arrays, the message buffer), the
//! plugin owns its descriptor (static, never freed) and its instances (freed by its own
//! `destroy`).
//!
//! Version 2 appends to version 1 and changes nothing in it: the descriptor gains
//! `node_slots`, `node` and `energy` after `fatigue`, the material call gains `volume`,
//! `node` and `far` after `broken`. A v1 plugin (descriptor `abi_version` 1, of the v1
//! size, [`V1_DESCRIPTOR_SIZE`]) loads as a bond-based law without energy and reads only
//! the v1 prefix of each call; the entry symbol stays `peri_plugin_v1` for both.
//!
//! A v2 material may keep per-node state (`node_slots` values a node): before the bonds'
//! forces of a step, the host calls `node` once per node with the node's bonds of the
//! law, and the node writes its state (a state-based model's weighted volume and
//! dilatation); the bond call then sees the node's state and each far end's. `energy`
//! returns a node's strain energy density from the same inputs.
//!
//! Thread rules: `create` and `destroy` are called from one thread at a time; `material`,
//! `node`, `energy` and `fatigue` are called from several threads at once, on disjoint
//! arrays, with the same instance — an instance must not change after `create`.
//!
//! Status codes: [`OK`], [`ERROR`] (the plugin refused: message written), [`PANIC`] (the
//! plugin panicked; caught, message written).

use std::ffi::{c_char, c_void};

/// Success.
pub const OK: i32 = 0;
/// The plugin reports an error; the message buffer says why.
pub const ERROR: i32 = 1;
/// The plugin panicked (caught before the boundary); the message buffer says where.
pub const PANIC: i32 = 2;

/// The law does not provide this call (an `energy` call may answer so: the host then
/// leaves the law's energy out and says so).
pub const UNSUPPORTED: i32 = 3;

/// A material plugin: a bond law.
pub const KIND_MATERIAL: u32 = 1;
/// A fatigue plugin: a remaining-life law.
pub const KIND_FATIGUE: u32 = 2;

/// One parameter of a plugin.
#[repr(C)]
#[derive(Debug, Clone, Copy)]
pub struct ParamSpec {
    /// Name (NUL-terminated UTF-8), as written in a deck.
    pub name: *const c_char,
    /// Unit of the value in SI, as a deck writes it (`1` for a plain number, `Pa`, `m`…).
    pub unit: *const c_char,
    /// One-line description.
    pub doc: *const c_char,
    /// Default value (in `unit`); ignored when `required` is 1.
    pub default: f64,
    /// 1 when the deck must give it.
    pub required: u8,
}

/// A buffer the host owns, for the plugin's error message (UTF-8, truncated to fit,
/// NUL-terminated).
#[repr(C)]
#[derive(Debug)]
pub struct Message {
    /// Start of the buffer.
    pub buf: *mut c_char,
    /// Its size in bytes.
    pub cap: usize,
}

/// One batch of bonds for a material's bond law (see `author::Bonds`).
#[repr(C)]
#[derive(Debug)]
pub struct MaterialCall {
    /// Bonds in the batch.
    pub n: usize,
    /// Micromodulus c of their pair [N/m⁶].
    pub micromodulus: f64,
    /// Horizon δ of their pair [m].
    pub horizon: f64,
    /// `n` stretches.
    pub stretch: *const f64,
    /// `n` reference lengths [m].
    pub length: *const f64,
    /// `n × state_slots` state values, read and written.
    pub state: *mut f64,
    /// `n` bond force densities [N/m⁶], written.
    pub force: *mut f64,
    /// `n` flags, written: 1 where the bond breaks.
    pub broken: *mut u8,
    /// (v2) `n` far volumes β V_j [m³], the partial-volume factor β in; 0 for a bond
    /// that is broken (in a node or energy call, where the whole family is passed).
    pub volume: *const f64,
    /// (v2) The node's `node_slots` state values: written by the node call, read by the
    /// others.
    pub node: *mut f64,
    /// (v2) `n × node_slots` state values of the bonds' far ends, bond after bond (bond
    /// and energy calls; read only).
    pub far: *const f64,
}

/// What an energy call returns for one node.
#[repr(C)]
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct NodeEnergy {
    /// Strain energy density held by the node's bonds now [J/m³] (its share: each end of
    /// a bond-based law's bond holds half).
    pub stored: f64,
    /// Work dissipated in the node's bonds since they were made [J/m³] (plastic flow,
    /// damage): energy the law has taken from the model for good.
    pub dissipated: f64,
}

/// One batch of bonds at the end of a load cycle for a fatigue law.
#[repr(C)]
#[derive(Debug)]
pub struct FatigueCall {
    /// Bonds in the batch.
    pub n: usize,
    /// Real cycles the simulated one stands for.
    pub cycles: f64,
    /// `n` largest stretches over the cycle.
    pub stretch_max: *const f64,
    /// `n` least stretches over the cycle.
    pub stretch_min: *const f64,
    /// `n` remaining lives, read and written.
    pub life: *mut f64,
    /// `n` flags, written: 1 where the bond breaks.
    pub broken: *mut u8,
}

/// Makes an instance from `n` parameter values (in the descriptor's order, SI); writes
/// it to `out` and returns [`OK`], or writes a message and returns [`ERROR`]/[`PANIC`].
pub type CreateFn = unsafe extern "C" fn(
    values: *const f64,
    n: usize,
    out: *mut *mut c_void,
    msg: *mut Message,
) -> i32;
/// Frees an instance made by `create`.
pub type DestroyFn = unsafe extern "C" fn(instance: *mut c_void);
/// Evaluates a material batch.
pub type MaterialFn = unsafe extern "C" fn(
    instance: *const c_void,
    call: *const MaterialCall,
    msg: *mut Message,
) -> i32;
/// (v2) A node's pass over its family, before the bonds' forces: writes `call.node`.
pub type NodeFn = unsafe extern "C" fn(
    instance: *const c_void,
    call: *const MaterialCall,
    msg: *mut Message,
) -> i32;
/// (v2) A node's energy from its family (`call.force` and `call.broken` are null): writes
/// `out` and returns [`OK`], or returns [`UNSUPPORTED`] when the law knows no energy.
pub type EnergyFn = unsafe extern "C" fn(
    instance: *const c_void,
    call: *const MaterialCall,
    out: *mut NodeEnergy,
    msg: *mut Message,
) -> i32;
/// Evaluates a fatigue batch.
pub type FatigueFn = unsafe extern "C" fn(
    instance: *const c_void,
    call: *const FatigueCall,
    msg: *mut Message,
) -> i32;

/// What the entry symbol returns.
#[repr(C)]
#[derive(Debug)]
pub struct Descriptor {
    /// [`crate::ABI_VERSION`] the plugin was built for.
    pub abi_version: u32,
    /// `size_of::<Descriptor>()` as the plugin knows it.
    pub size: u32,
    /// [`KIND_MATERIAL`] or [`KIND_FATIGUE`].
    pub kind: u32,
    /// Model name (NUL-terminated UTF-8).
    pub name: *const c_char,
    /// Plugin version (NUL-terminated UTF-8).
    pub version: *const c_char,
    /// One-line description.
    pub doc: *const c_char,
    /// `n_params` parameters.
    pub params: *const ParamSpec,
    /// Number of parameters.
    pub n_params: usize,
    /// State values per bond (materials; 0 for none).
    pub state_slots: usize,
    /// See [`CreateFn`].
    pub create: CreateFn,
    /// See [`DestroyFn`].
    pub destroy: DestroyFn,
    /// Set for materials.
    pub material: Option<MaterialFn>,
    /// Set for fatigue laws.
    pub fatigue: Option<FatigueFn>,
    /// (v2) State values per node (materials; 0 for a bond-based law).
    pub node_slots: usize,
    /// (v2) The node pass; must be set when `node_slots` > 0.
    pub node: Option<NodeFn>,
    /// (v2) The energy call, if the law has one.
    pub energy: Option<EnergyFn>,
}

/// The size of a version-1 descriptor [bytes]: everything before `node_slots`.
pub const V1_DESCRIPTOR_SIZE: usize = std::mem::offset_of!(Descriptor, node_slots);

/// The entry symbol's type.
pub type EntryFn = unsafe extern "C" fn() -> *const Descriptor;
