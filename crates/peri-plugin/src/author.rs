//! What a plugin author writes: a type implementing [`Material`] (or [`Fatigue`]) and one
//! line, `peri_plugin::export_material!(MyLaw);`. Everything unsafe — the descriptor,
//! the C strings, the `extern "C"` shims, catching panics — is here.
//!
//! ```
//! use peri_plugin::{Bonds, Material, Param};
//!
//! /// Linear bonds that break past a critical stretch: PMB without compression.
//! pub struct Linear { s0: f64 }
//!
//! impl Material for Linear {
//!     const NAME: &'static str = "linear";
//!     const VERSION: &'static str = "1.0.0";
//!     const DOC: &'static str = "f = c s, breaks for good past s0";
//!     const PARAMS: &'static [Param] = &[Param::required("s0", "1", "critical stretch")];
//!     const STATE_SLOTS: usize = 0;
//!     fn create(p: &[f64]) -> Result<Self, String> {
//!         if p[0] > 0.0 { Ok(Linear { s0: p[0] }) } else { Err("s0 must be positive".into()) }
//!     }
//!     fn forces(&self, b: &mut Bonds<'_>) {
//!         for k in 0..b.stretch.len() {
//!             b.force[k] = b.micromodulus * b.stretch[k];
//!             b.broken[k] = (b.stretch[k] > self.s0) as u8;
//!         }
//!     }
//! }
//! peri_plugin::export_material!(Linear);
//! ```

use std::cell::Cell;
use std::ffi::{c_char, c_void, CString};
use std::panic::{catch_unwind, AssertUnwindSafe};

use crate::abi::{self, Descriptor, FatigueCall, MaterialCall, Message, NodeEnergy, ParamSpec};

/// A parameter as the author declares it.
#[derive(Debug, Clone, Copy)]
pub struct Param {
    /// Name, as written in a deck.
    pub name: &'static str,
    /// SI unit of the value, as a deck writes it: `1` for a plain number, `Pa`, `m`, `J/m^2`…
    pub unit: &'static str,
    /// Default; `None` makes the parameter required.
    pub default: Option<f64>,
    /// One-line description.
    pub doc: &'static str,
}

impl Param {
    /// A parameter the deck must give.
    pub const fn required(name: &'static str, unit: &'static str, doc: &'static str) -> Self {
        Self {
            name,
            unit,
            default: None,
            doc,
        }
    }

    /// A parameter with a default.
    pub const fn optional(
        name: &'static str,
        unit: &'static str,
        default: f64,
        doc: &'static str,
    ) -> Self {
        Self {
            name,
            unit,
            default: Some(default),
            doc,
        }
    }
}

/// A batch of bonds of one pair, as a material sees it.
pub struct Bonds<'a> {
    /// Micromodulus c of the pair [N/m⁶].
    pub micromodulus: f64,
    /// Horizon δ of the pair [m].
    pub horizon: f64,
    /// Stretch of each bond.
    pub stretch: &'a [f64],
    /// Reference length of each bond [m].
    pub length: &'a [f64],
    /// Far volume β V_j of each bond [m³] (β the partial-volume factor).
    pub volume: &'a [f64],
    /// `STATE_SLOTS` values per bond, bond after bond (0 for a new bond): update them.
    pub state: &'a mut [f64],
    /// The node's `NODE_SLOTS` values, as its last node pass left them.
    pub node: &'a [f64],
    /// `NODE_SLOTS` values per bond: the far end's node state, bond after bond.
    pub far: &'a [f64],
    /// Write the bond force density f [N/m⁶] of each bond here (tension positive).
    pub force: &'a mut [f64],
    /// Write 1 where a bond breaks now.
    pub broken: &'a mut [u8],
}

/// A node's whole family of the law, as its node pass and its energy see it. Broken
/// bonds are in it with volume 0: weigh every sum by `volume`.
pub struct Family<'a> {
    /// Micromodulus c of the pair [N/m⁶].
    pub micromodulus: f64,
    /// Horizon δ of the pair [m].
    pub horizon: f64,
    /// Stretch of each bond.
    pub stretch: &'a [f64],
    /// Reference length of each bond [m].
    pub length: &'a [f64],
    /// Far volume β V_j of each bond [m³]; 0 for a broken bond.
    pub volume: &'a [f64],
    /// `STATE_SLOTS` values per bond, bond after bond.
    pub state: &'a [f64],
    /// `NODE_SLOTS` values per bond: the far end's node state (energy calls only; empty
    /// in the node pass, which runs before the far ends have theirs).
    pub far: &'a [f64],
}

/// A node's energy, as [`Material::energy`] returns it.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Energy {
    /// Strain energy density the node's bonds hold now [J/m³] (the node's share: of a
    /// bond-based bond, half its energy).
    pub stored: f64,
    /// Work dissipated in the node's bonds since they were made [J/m³] (plastic flow,
    /// damage), for the energy balance.
    pub dissipated: f64,
}

/// A bond law. Called from many threads at once on disjoint batches: `&self` only, so
/// keep the instance immutable. Be deterministic: both ends of a bond are evaluated
/// separately and must agree.
pub trait Material: Send + Sync + Sized + 'static {
    /// Model name, as decks name it.
    const NAME: &'static str;
    /// Plugin version.
    const VERSION: &'static str;
    /// One-line description.
    const DOC: &'static str;
    /// Parameters, in the order `create` receives them.
    const PARAMS: &'static [Param];
    /// State values per bond.
    const STATE_SLOTS: usize;
    /// Makes an instance from the parameter values (SI, in `PARAMS` order, defaults
    /// filled in), or says what is wrong with them.
    fn create(params: &[f64]) -> Result<Self, String>;
    /// State values per node (0, the default: a bond-based law). With some, the host
    /// calls [`Material::node`] for every node before the bonds' forces of each step,
    /// keeps the values (0 at first), gives the ghosts of other ranks theirs and
    /// checkpoints them.
    const NODE_SLOTS: usize = 0;
    /// Fills `force` and `broken`, updating `state`.
    fn forces(&self, bonds: &mut Bonds<'_>);
    /// The node pass of a state-based law: reduces the node's family into its
    /// `NODE_SLOTS` values `node` (read and written), such as a weighted volume and a
    /// dilatation. Called again with the same positions it must give the same values.
    fn node(&self, family: &Family<'_>, node: &mut [f64]) {
        let _ = (family, node);
    }
    /// The node's strain energy density and the work dissipated in its bonds, with
    /// `node` its state, or `None` (the default) when the law knows no energy: the host
    /// then leaves its bonds out of the energies and says so.
    fn energy(&self, family: &Family<'_>, node: &[f64]) -> Option<Energy> {
        let _ = (family, node);
        None
    }
}

/// A batch of bonds at the end of a cycle, as a fatigue law sees it.
pub struct Cycle<'a> {
    /// Real load cycles the simulated one stands for.
    pub cycles: f64,
    /// Largest stretch of each bond over the cycle.
    pub stretch_max: &'a [f64],
    /// Least stretch of each bond over the cycle.
    pub stretch_min: &'a [f64],
    /// Remaining life λ of each bond (1 when new): update it.
    pub life: &'a mut [f64],
    /// Write 1 where a bond breaks now.
    pub broken: &'a mut [u8],
}

/// A fatigue law; the same thread rules as [`Material`].
///
/// ```
/// use peri_plugin::{Cycle, Fatigue, Param};
///
/// /// Miner's rule with a power law: each cycle of strain range ε spends A·ε^m of life.
/// pub struct Miner { a: f64, m: f64 }
///
/// impl Fatigue for Miner {
///     const NAME: &'static str = "miner";
///     const VERSION: &'static str = "1.0.0";
///     const DOC: &'static str = "dλ/dN = −A ε^m";
///     const PARAMS: &'static [Param] = &[
///         Param::required("A", "1", "life spent per cycle at unit strain range"),
///         Param::optional("m", "1", 2.0, "exponent"),
///     ];
///     fn create(p: &[f64]) -> Result<Self, String> {
///         Ok(Miner { a: p[0], m: p[1] })
///     }
///     fn cycle(&self, b: &mut Cycle<'_>) {
///         for k in 0..b.life.len() {
///             let range = b.stretch_max[k] - b.stretch_min[k];
///             b.life[k] -= b.cycles * self.a * range.powf(self.m);
///             b.broken[k] = (b.life[k] <= 0.0) as u8;
///         }
///     }
/// }
/// peri_plugin::export_fatigue!(Miner);
/// ```
pub trait Fatigue: Send + Sync + Sized + 'static {
    /// Model name, as decks name it.
    const NAME: &'static str;
    /// Plugin version.
    const VERSION: &'static str;
    /// One-line description.
    const DOC: &'static str;
    /// Parameters, in the order `create` receives them.
    const PARAMS: &'static [Param];
    /// Makes an instance from the parameter values, or says what is wrong with them.
    fn create(params: &[f64]) -> Result<Self, String>;
    /// Updates `life` and marks the bonds that break.
    fn cycle(&self, bonds: &mut Cycle<'_>);
}

/// The descriptor and everything it points at, owned for the life of the library.
pub struct Exported {
    _strings: Vec<CString>,
    _params: Vec<ParamSpec>,
    descriptor: Descriptor,
}

// SAFETY: the raw pointers in `descriptor` point into `_strings` and `_params`, which
// are never changed after construction; sharing them read-only between threads is safe.
unsafe impl Sync for Exported {}
// SAFETY: as above; moving the owner moves no pointee (heap buffers stay put).
unsafe impl Send for Exported {}

fn c(strings: &mut Vec<CString>, s: &str) -> *const c_char {
    let cs = CString::new(s.replace('\0', " ")).expect("NULs replaced");
    let p = cs.as_ptr();
    strings.push(cs);
    p
}

impl Exported {
    #[allow(clippy::too_many_arguments)]
    fn build(
        kind: u32,
        name: &str,
        version: &str,
        doc: &str,
        params: &[Param],
        slots: usize,
        create: abi::CreateFn,
        destroy: abi::DestroyFn,
    ) -> Self {
        let mut strings = Vec::new();
        let specs: Vec<ParamSpec> = params
            .iter()
            .map(|p| ParamSpec {
                name: c(&mut strings, p.name),
                unit: c(&mut strings, p.unit),
                doc: c(&mut strings, p.doc),
                default: p.default.unwrap_or(f64::NAN),
                required: p.default.is_none() as u8,
            })
            .collect();
        let descriptor = Descriptor {
            abi_version: crate::ABI_VERSION,
            size: std::mem::size_of::<Descriptor>() as u32,
            kind,
            name: c(&mut strings, name),
            version: c(&mut strings, version),
            doc: c(&mut strings, doc),
            params: specs.as_ptr(),
            n_params: specs.len(),
            state_slots: slots,
            create,
            destroy,
            material: None,
            fatigue: None,
            node_slots: 0,
            node: None,
            energy: None,
        };
        Self {
            _strings: strings,
            _params: specs,
            descriptor,
        }
    }

    /// The export of material `T` (used by [`crate::export_material!`]).
    pub fn material<T: Material>() -> Self {
        let mut e = Self::build(
            abi::KIND_MATERIAL,
            T::NAME,
            T::VERSION,
            T::DOC,
            T::PARAMS,
            T::STATE_SLOTS,
            create_material::<T>,
            destroy::<T>,
        );
        e.descriptor.material = Some(material_call::<T>);
        e.descriptor.node_slots = T::NODE_SLOTS;
        e.descriptor.node = (T::NODE_SLOTS > 0).then_some(node_call::<T> as abi::NodeFn);
        e.descriptor.energy = Some(energy_call::<T>);
        e
    }

    /// The export of fatigue law `T` (used by [`crate::export_fatigue!`]).
    pub fn fatigue<T: Fatigue>() -> Self {
        let mut e = Self::build(
            abi::KIND_FATIGUE,
            T::NAME,
            T::VERSION,
            T::DOC,
            T::PARAMS,
            0,
            create_fatigue::<T>,
            destroy::<T>,
        );
        e.descriptor.fatigue = Some(fatigue_call::<T>);
        e
    }

    /// The descriptor, for the entry symbol to return.
    pub fn descriptor(&self) -> *const Descriptor {
        &self.descriptor
    }
}

/// Writes `text` into the host's buffer, truncated at a character boundary.
fn say(msg: *mut Message, text: &str) {
    // SAFETY: the host passes a valid buffer of `cap` bytes (or a null pointer).
    unsafe {
        if msg.is_null() || (*msg).buf.is_null() || (*msg).cap == 0 {
            return;
        }
        let cap = (*msg).cap - 1;
        let mut end = text.len().min(cap);
        while !text.is_char_boundary(end) {
            end -= 1;
        }
        std::ptr::copy_nonoverlapping(text.as_ptr(), (*msg).buf as *mut u8, end);
        *(*msg).buf.add(end) = 0;
    }
}

thread_local! {
    /// Whether this thread is inside a call from the host (see [`guarded`]).
    static INSIDE: Cell<bool> = const { Cell::new(false) };
    /// Where the last panic inside a call happened (`file:line:column`).
    static PANICKED_AT: Cell<Option<String>> = const { Cell::new(None) };
}

/// Installs, once, a panic hook that keeps quiet about panics inside calls from the host
/// (their message, with the place, goes back to the host, which reports it once) and
/// hands every other panic to the hook there was before.
fn quiet_panics_inside_calls() {
    static ONCE: std::sync::Once = std::sync::Once::new();
    ONCE.call_once(|| {
        let before = std::panic::take_hook();
        std::panic::set_hook(Box::new(move |info| {
            if INSIDE.with(Cell::get) {
                let at = info
                    .location()
                    .map(|l| format!("{}:{}:{}", l.file(), l.line(), l.column()));
                PANICKED_AT.with(|p| p.set(at));
            } else {
                before(info);
            }
        }));
    });
}

fn panic_text(p: Box<dyn std::any::Any + Send>) -> String {
    let what = p
        .downcast_ref::<&str>()
        .map(|s| s.to_string())
        .or_else(|| p.downcast_ref::<String>().cloned())
        .unwrap_or_else(|| "(no message)".into());
    match PANICKED_AT.with(Cell::take) {
        Some(at) => format!("the plugin panicked at {at}: {what}"),
        None => format!("the plugin panicked: {what}"),
    }
}

/// Runs `f`, turning an error or a panic into a status code and a message.
fn guarded(msg: *mut Message, f: impl FnOnce() -> Result<(), String>) -> i32 {
    quiet_panics_inside_calls();
    INSIDE.with(|i| i.set(true));
    let result = catch_unwind(AssertUnwindSafe(f));
    INSIDE.with(|i| i.set(false));
    match result {
        Ok(Ok(())) => abi::OK,
        Ok(Err(e)) => {
            say(msg, &e);
            abi::ERROR
        }
        Err(p) => {
            say(msg, &panic_text(p));
            abi::PANIC
        }
    }
}

/// The body of both create shims: checks the count, makes the instance, hands it out.
fn create_with<T>(
    values: *const f64,
    n: usize,
    out: *mut *mut c_void,
    msg: *mut Message,
    expected: usize,
    make: fn(&[f64]) -> Result<T, String>,
) -> i32 {
    guarded(msg, || {
        if n != expected {
            return Err(format!("expected {expected} parameters, got {n}"));
        }
        let v = if n == 0 {
            &[][..]
        } else {
            // SAFETY: the host passes `n` values (checked against the parameters above).
            unsafe { std::slice::from_raw_parts(values, n) }
        };
        let inst = Box::new(make(v)?);
        // SAFETY: `out` is a valid pointer from the host.
        unsafe { *out = Box::into_raw(inst) as *mut c_void };
        Ok(())
    })
}

unsafe extern "C" fn create_material<T: Material>(
    values: *const f64,
    n: usize,
    out: *mut *mut c_void,
    msg: *mut Message,
) -> i32 {
    create_with(values, n, out, msg, T::PARAMS.len(), T::create)
}

unsafe extern "C" fn create_fatigue<T: Fatigue>(
    values: *const f64,
    n: usize,
    out: *mut *mut c_void,
    msg: *mut Message,
) -> i32 {
    create_with(values, n, out, msg, T::PARAMS.len(), T::create)
}

unsafe extern "C" fn destroy<T>(instance: *mut c_void) {
    if !instance.is_null() {
        // SAFETY: made by `Box::into_raw` in our create, freed once by the host's drop.
        drop(unsafe { Box::from_raw(instance as *mut T) });
    }
}

unsafe extern "C" fn material_call<T: Material>(
    instance: *const c_void,
    call: *const MaterialCall,
    msg: *mut Message,
) -> i32 {
    guarded(msg, || {
        // SAFETY: the host passes an instance from our create and arrays of the stated
        // lengths, disjoint from every other call's.
        let (t, c) = unsafe { (&*(instance as *const T), &*call) };
        let (n, ns) = (c.n, T::NODE_SLOTS);
        // SAFETY: arrays of `n` (state: `n × STATE_SLOTS`, far: `n × NODE_SLOTS`) values
        // and the node's `NODE_SLOTS`, as the ABI says.
        let mut b = unsafe {
            Bonds {
                micromodulus: c.micromodulus,
                horizon: c.horizon,
                stretch: slice(c.stretch, n),
                length: slice(c.length, n),
                volume: slice(c.volume, n),
                state: slice_mut(c.state, n * T::STATE_SLOTS),
                node: slice(c.node, ns),
                far: slice(c.far, n * ns),
                force: slice_mut(c.force, n),
                broken: slice_mut(c.broken, n),
            }
        };
        t.forces(&mut b);
        Ok(())
    })
}

/// `n` values at `p`; empty for `n` = 0, whatever `p` is.
///
/// # Safety
/// `p` must point to `n` readable values when `n` > 0.
unsafe fn slice<'a, T>(p: *const T, n: usize) -> &'a [T] {
    if n == 0 {
        &[]
    } else {
        // SAFETY: per the contract above.
        unsafe { std::slice::from_raw_parts(p, n) }
    }
}

/// `n` values at `p`, writable; empty for `n` = 0.
///
/// # Safety
/// `p` must point to `n` writable values, used by nothing else, when `n` > 0.
unsafe fn slice_mut<'a, T>(p: *mut T, n: usize) -> &'a mut [T] {
    if n == 0 {
        &mut []
    } else {
        // SAFETY: per the contract above.
        unsafe { std::slice::from_raw_parts_mut(p, n) }
    }
}

/// The family of a node or energy call; `far` only where `with_far`.
///
/// # Safety
/// As in `material_call`.
unsafe fn family<'a, T: Material>(c: &'a MaterialCall, with_far: bool) -> Family<'a> {
    let n = c.n;
    let far = if with_far { n * T::NODE_SLOTS } else { 0 };
    // SAFETY: per the ABI, arrays of these lengths.
    unsafe {
        Family {
            micromodulus: c.micromodulus,
            horizon: c.horizon,
            stretch: slice(c.stretch, n),
            length: slice(c.length, n),
            volume: slice(c.volume, n),
            state: slice(c.state, n * T::STATE_SLOTS),
            far: slice(c.far, far),
        }
    }
}

unsafe extern "C" fn node_call<T: Material>(
    instance: *const c_void,
    call: *const MaterialCall,
    msg: *mut Message,
) -> i32 {
    guarded(msg, || {
        // SAFETY: as in `material_call`; the node's slots are this call's alone.
        let (t, c) = unsafe { (&*(instance as *const T), &*call) };
        // SAFETY: as above.
        let (fam, node) = unsafe { (family::<T>(c, false), slice_mut(c.node, T::NODE_SLOTS)) };
        t.node(&fam, node);
        Ok(())
    })
}

unsafe extern "C" fn energy_call<T: Material>(
    instance: *const c_void,
    call: *const MaterialCall,
    out: *mut NodeEnergy,
    msg: *mut Message,
) -> i32 {
    let mut known = true;
    let status = guarded(msg, || {
        // SAFETY: as in `material_call`.
        let (t, c) = unsafe { (&*(instance as *const T), &*call) };
        // SAFETY: as above.
        let (fam, node) = unsafe { (family::<T>(c, true), slice(c.node, T::NODE_SLOTS)) };
        match t.energy(&fam, node) {
            Some(e) => {
                // SAFETY: `out` is the host's, valid for the call.
                unsafe {
                    *out = NodeEnergy {
                        stored: e.stored,
                        dissipated: e.dissipated,
                    }
                };
            }
            None => known = false,
        }
        Ok(())
    });
    if status == abi::OK && !known {
        abi::UNSUPPORTED
    } else {
        status
    }
}

unsafe extern "C" fn fatigue_call<T: Fatigue>(
    instance: *const c_void,
    call: *const FatigueCall,
    msg: *mut Message,
) -> i32 {
    guarded(msg, || {
        // SAFETY: as in `material_call`.
        let (t, c) = unsafe { (&*(instance as *const T), &*call) };
        let n = c.n;
        // SAFETY: arrays of `n` values, as the ABI says.
        let mut b = unsafe {
            Cycle {
                cycles: c.cycles,
                stretch_max: std::slice::from_raw_parts(c.stretch_max, n),
                stretch_min: std::slice::from_raw_parts(c.stretch_min, n),
                life: std::slice::from_raw_parts_mut(c.life, n),
                broken: std::slice::from_raw_parts_mut(c.broken, n),
            }
        };
        t.cycle(&mut b);
        Ok(())
    })
}

/// Exports a [`Material`] type as this library's plugin: `peri_plugin::export_material!(MyLaw);`
#[macro_export]
macro_rules! export_material {
    ($t:ty) => {
        /// The peri plugin entry point (its descriptor says the ABI version).
        #[no_mangle]
        pub extern "C" fn peri_plugin_v1() -> *const $crate::abi::Descriptor {
            static EXPORT: ::std::sync::OnceLock<$crate::author::Exported> =
                ::std::sync::OnceLock::new();
            EXPORT
                .get_or_init($crate::author::Exported::material::<$t>)
                .descriptor()
        }
    };
}

/// Exports a [`Fatigue`] type as this library's plugin: `peri_plugin::export_fatigue!(MyLaw);`
#[macro_export]
macro_rules! export_fatigue {
    ($t:ty) => {
        /// The peri plugin entry point (its descriptor says the ABI version).
        #[no_mangle]
        pub extern "C" fn peri_plugin_v1() -> *const $crate::abi::Descriptor {
            static EXPORT: ::std::sync::OnceLock<$crate::author::Exported> =
                ::std::sync::OnceLock::new();
            EXPORT
                .get_or_init($crate::author::Exported::fatigue::<$t>)
                .descriptor()
        }
    };
}
