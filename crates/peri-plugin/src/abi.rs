//! The C ABI, version 1. Every type here is `#[repr(C)]`; every function is
//! `extern "C"`; the host owns every buffer passed in (arrays, the message buffer), the
//! plugin owns its descriptor (static, never freed) and its instances (freed by its own
//! `destroy`).
//!
//! Thread rules: `create` and `destroy` are called from one thread at a time; `material`
//! and `fatigue` are called from several threads at once, on disjoint arrays, with the
//! same instance — an instance must not change after `create`.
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
}

/// The entry symbol's type.
pub type EntryFn = unsafe extern "C" fn() -> *const Descriptor;
