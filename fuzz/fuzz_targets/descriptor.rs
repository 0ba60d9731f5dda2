//! Plugin descriptors as a plugin's author might get them wrong, read and checked by the
//! loader, then described to the deck checker for a deck that uses the plugin.
//!
//! The input is cut at NUL bytes into fields: kind, name, version, doc, then per
//! parameter its name, unit, description, default and whether it is required.
#![no_main]

use std::ffi::{c_char, c_void, CString};
use std::path::{Path, PathBuf};

use peri_deck::{PluginHost, PluginInfo, PluginKind, PluginModel, PluginParam};
use peri_plugin::abi::{self, Descriptor, Message, ParamSpec};
use peri_plugin::host::{read_descriptor, Kind};

unsafe extern "C" fn create(_: *const f64, _: usize, _: *mut *mut c_void, _: *mut Message) -> i32 {
    abi::ERROR
}
unsafe extern "C" fn destroy(_: *mut c_void) {}
unsafe extern "C" fn material(
    _: *const c_void,
    _: *const abi::MaterialCall,
    _: *mut Message,
) -> i32 {
    abi::ERROR
}

/// Describes the one plugin it was given, and makes nothing.
struct Given(PluginInfo);

impl PluginHost for Given {
    fn describe(&self, _: &str, _: &Path) -> Result<PluginInfo, String> {
        Ok(self.0.clone())
    }
    fn instantiate(&self, _: &PluginInfo, _: &[f64]) -> Result<PluginModel, String> {
        Err("this host makes nothing".into())
    }
}

libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    let mut fields = data.split(|&b| b == 0);
    let mut next = || fields.next().unwrap_or_default();
    let head = next();
    let kind = head.first().map_or(1, |&k| u32::from(k % 4));
    let has_fn = head.get(1).is_none_or(|&b| b % 8 != 0);
    let n_params = head.get(2).map_or(0, |&n| usize::from(n % 80));
    let slots = head.get(3).map_or(0, |&n| usize::from(n));
    // Per-node state, with or without the node pass it needs.
    let node_slots = head.get(5).map_or(0, |&n| usize::from(n % 80));
    let has_node = head.get(6).is_none_or(|&b| b % 4 != 0);
    let c = |b: &[u8]| CString::new(b).expect("no NUL inside a field");
    let (name, version, doc) = (c(next()), c(next()), c(next()));
    let mut owned = Vec::new();
    let mut specs = Vec::new();
    for _ in 0..n_params {
        let (pn, pu, pd) = (c(next()), c(next()), c(next()));
        let raw = next();
        let default = raw
            .get(..8)
            .map_or(1.0, |b| f64::from_le_bytes(b.try_into().unwrap()));
        let required = raw.get(8).map_or(0, |&r| r % 3);
        specs.push(ParamSpec {
            name: pn.as_ptr(),
            unit: pu.as_ptr(),
            doc: pd.as_ptr(),
            default,
            required,
        });
        owned.push((pn, pu, pd));
    }
    let null_name = head.get(4).is_some_and(|&b| b == 0xff);
    let d = Descriptor {
        abi_version: peri_plugin::ABI_VERSION,
        size: std::mem::size_of::<Descriptor>() as u32,
        kind,
        name: if null_name {
            std::ptr::null()
        } else {
            name.as_ptr() as *const c_char
        },
        version: version.as_ptr(),
        doc: doc.as_ptr(),
        params: if specs.is_empty() {
            std::ptr::null()
        } else {
            specs.as_ptr()
        },
        n_params,
        state_slots: slots,
        create,
        destroy,
        material: has_fn.then_some(material as abi::MaterialFn),
        fatigue: None,
        node_slots,
        node: has_node.then_some(material as abi::NodeFn),
        energy: None,
    };
    // SAFETY: every pointer is null or a live NUL-terminated string; `params` holds
    // `n_params` entries (all of them made above).
    let Ok(desc) = (unsafe { read_descriptor(&d) }) else {
        return;
    };
    assert_eq!(desc.kind, Kind::Material);
    assert_eq!(desc.params.len(), n_params);
    assert!(desc.node_slots <= 64 && (desc.node_slots == 0 || has_node));
    let info = PluginInfo {
        name: desc.name.clone(),
        location: PathBuf::from("/fuzz/libperi_fuzz.so"),
        kind: PluginKind::Material,
        params: desc
            .params
            .iter()
            .map(|p| PluginParam {
                name: p.name.clone(),
                unit: p.unit.clone(),
                default: p.default,
            })
            .collect(),
    };
    // A deck that gives the first parameter a value in its own unit, or a number.
    let value = desc.params.first().map_or(String::new(), |p| {
        format!(
            ", {} = 1.5 {}",
            p.name,
            if p.unit == "1" { "" } else { &p.unit }
        )
    });
    let text = format!(
        "material m {{ model = plugin(\"{}\"{value})  density = 1000 kg/m^3  bulk_modulus = 1 GPa }}\nbody b {{ material = m  lattice = cubic(spacing = 1 mm)  horizon = 3 mm  shape = box(min = (0, 0, 0), max = (4 mm, 4 mm, 4 mm)) }}\nrun {{ steps = 1 }}\n",
        desc.name
    );
    if let Err(e) = peri_deck::load_str_with(&text, "fuzz.peri", Path::new("."), &[], &Given(info))
    {
        assert!(!e.render().is_empty());
    }
});
