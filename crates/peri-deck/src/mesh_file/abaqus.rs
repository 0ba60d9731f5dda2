//! Abaqus input files (`.inp`), flat: `*NODE`, `*ELEMENT` (C3D4, C3D6, C3D8 and their
//! variants, C3D5), `*ELSET` and `*NSET` (lists, other sets' names, `GENERATE` ranges);
//! every other keyword and its data are skipped. Keywords and set names are
//! case-insensitive, as in Abaqus: set names are kept in capitals.

use std::collections::BTreeMap;

use super::{Element, Group, Mesh, NodeIds};
use peri_core::ElementKind;

/// What the data lines under the current keyword are.
enum Data {
    Nodes(Option<String>),
    Elements(ElementKind, usize, Option<String>),
    Set {
        name: String,
        nodes: bool,
        generate: bool,
    },
    Skip,
}

/// A set as written: numbers, and names of other sets of its kind.
#[derive(Default)]
struct Listed {
    ids: Vec<(u64, usize)>,
    /// `GENERATE` lines: first, last, step, line; expanded only as far as the file has
    /// the items (a range past them is refused at its first missing number).
    ranges: Vec<(u64, u64, u64, usize)>,
    sets: Vec<(String, usize)>,
}

/// The element kind and node count of an Abaqus element type, or why it is not read.
fn element_type(t: &str) -> Result<(ElementKind, usize), String> {
    use ElementKind::*;
    let base: String = t
        .chars()
        .take_while(|c| c.is_ascii_alphanumeric())
        .collect();
    let solid = |prefix: &str| base.starts_with(prefix);
    if solid("C3D10") || solid("C3D20") || solid("C3D15") || solid("C3D27") || solid("C3D13") {
        return Err(format!("{t} is a second-order element; peri reads first-order ones (C3D4, C3D5, C3D6, C3D8): mesh with linear elements"));
    }
    if solid("C3D4") {
        return Ok((Tetrahedron, 4));
    }
    if solid("C3D8") {
        return Ok((Hexahedron, 8));
    }
    if solid("C3D6") {
        return Ok((Wedge, 6));
    }
    if solid("C3D5") {
        return Ok((Pyramid, 5));
    }
    let planar = [
        "S", "CPS", "CPE", "CAX", "M3D", "R3D", "SFM", "STRI", "B2", "B3", "T2D", "T3D",
    ];
    if planar.iter().any(|p| base.starts_with(p)) {
        return Err(format!("{t} is a shell, plane, beam or truss element; peri needs volume elements (C3D4, C3D5, C3D6, C3D8): mesh the solid"));
    }
    Err(format!(
        "element type {t} is not one peri reads (C3D4, C3D5, C3D6, C3D8 and their variants)"
    ))
}

/// `KEY=VALUE` of a keyword line, by capitalised key.
fn params(line: &str) -> BTreeMap<String, String> {
    line.split(',')
        .skip(1)
        .map(|p| {
            let mut kv = p.splitn(2, '=');
            let k = kv.next().unwrap_or("").trim().to_ascii_uppercase();
            let v = kv.next().unwrap_or("").trim().to_owned();
            (k, v)
        })
        .collect()
}

/// Parses an Abaqus input file.
pub(super) fn parse(text: &str, scale: f64) -> Result<Mesh, String> {
    let mut mesh = Mesh::default();
    let mut ids = NodeIds::default();
    let mut element_ids: rustc_hash::FxHashMap<u64, u32> = Default::default();
    let mut elsets: BTreeMap<String, Listed> = BTreeMap::new();
    let mut nsets: BTreeMap<String, Listed> = BTreeMap::new();
    let mut data = Data::Skip;
    let mut pending: Vec<String> = Vec::new();
    let mut pending_line = 0;
    let mut lines = text.lines().enumerate().peekable();
    let mut keyword_seen = false;
    while let Some((k, raw)) = lines.next() {
        let line_no = k + 1;
        let line = raw.trim();
        if line.is_empty() || line.starts_with("**") {
            continue;
        }
        if let Some(kw) = line.strip_prefix('*') {
            keyword_seen = true;
            let name = kw
                .split(',')
                .next()
                .unwrap_or("")
                .trim()
                .to_ascii_uppercase();
            let p = params(line);
            data = match name.as_str() {
                "NODE" => Data::Nodes(p.get("NSET").map(|s| s.to_ascii_uppercase())),
                "ELEMENT" => {
                    let t = p
                        .get("TYPE")
                        .ok_or_else(|| format!("line {line_no}: *ELEMENT without TYPE="))?;
                    let (kind, n) = element_type(t).map_err(|e| format!("line {line_no}: {e}"))?;
                    Data::Elements(kind, n, p.get("ELSET").map(|s| s.to_ascii_uppercase()))
                }
                "ELSET" | "NSET" => {
                    let key = name.as_str();
                    let set = p
                        .get(key)
                        .ok_or_else(|| format!("line {line_no}: *{key} without {key}="))?;
                    Data::Set {
                        name: set.to_ascii_uppercase(),
                        nodes: key == "NSET",
                        generate: p.contains_key("GENERATE"),
                    }
                }
                "INSTANCE" => {
                    // An instance moved or turned has a data line before its end.
                    if let Some((_, next)) = lines.peek() {
                        if !next.trim().starts_with('*') {
                            return Err(format!("line {}: the instance is moved or turned, which peri does not apply: write the input file flat (Abaqus: Model › Edit Attributes › do not use parts and assemblies)", line_no + 1));
                        }
                    }
                    Data::Skip
                }
                _ => Data::Skip,
            };
            continue;
        }
        if !keyword_seen {
            return Err(format!(
                "line {line_no}: data before any keyword: not an Abaqus input file?"
            ));
        }
        let fields: Vec<&str> = line.split(',').map(str::trim).collect();
        match &data {
            Data::Skip => {}
            Data::Nodes(set) => {
                let num = |s: &str, what: &str| -> Result<f64, String> {
                    s.parse::<f64>()
                        .ok()
                        .filter(|x| x.is_finite())
                        .ok_or_else(|| format!("line {line_no}: `{s}` is not {what}"))
                };
                if fields.len() < 3 {
                    return Err(format!("line {line_no}: a node is `number, x, y, z`"));
                }
                let id: u64 = fields[0]
                    .parse()
                    .map_err(|_| format!("line {line_no}: `{}` is not a node number", fields[0]))?;
                let mut p = [0.0; 3];
                for (x, f) in p.iter_mut().zip(&fields[1..]) {
                    if !f.is_empty() {
                        *x = num(f, "a coordinate")?;
                    }
                }
                ids.add(&mut mesh, id, p, scale)
                    .map_err(|e| format!("line {line_no}: {e}"))?;
                if let Some(s) = set {
                    nsets.entry(s.clone()).or_default().ids.push((id, line_no));
                }
            }
            Data::Elements(kind, n, set) => {
                // An element's nodes may go on over several lines, each ending in a comma.
                if pending.is_empty() {
                    pending_line = line_no;
                }
                pending.extend(
                    fields
                        .iter()
                        .filter(|f| !f.is_empty())
                        .map(|f| f.to_string()),
                );
                if line.ends_with(',') && pending.len() < n + 1 {
                    continue;
                }
                let f = std::mem::take(&mut pending);
                if f.len() != n + 1 {
                    return Err(format!("line {pending_line}: a {} ({}) is `number` and {n} nodes; this has {} numbers", kind.name(), n, f.len()));
                }
                let id: u64 = f[0].parse().map_err(|_| {
                    format!("line {pending_line}: `{}` is not an element number", f[0])
                })?;
                let mut corners = Vec::with_capacity(*n);
                for s in &f[1..] {
                    let node: u64 = s
                        .parse()
                        .map_err(|_| format!("line {pending_line}: `{s}` is not a node number"))?;
                    corners.push(ids.get(node).ok_or_else(|| format!("line {pending_line}: element {id} names node {node}, which no *NODE gives (nodes come before the elements that use them)"))?);
                }
                let k = mesh.elements.len() as u32;
                if element_ids.insert(id, k).is_some() {
                    return Err(format!("line {pending_line}: element {id} is given twice"));
                }
                mesh.elements.push(Element {
                    kind: *kind,
                    corners,
                    id,
                    line: pending_line,
                });
                if let Some(s) = set {
                    elsets
                        .entry(s.clone())
                        .or_default()
                        .ids
                        .push((id, pending_line));
                }
            }
            Data::Set {
                name,
                nodes,
                generate,
            } => {
                let sets = if *nodes { &mut nsets } else { &mut elsets };
                let entry = sets.entry(name.clone()).or_default();
                let parsed: Vec<Option<u64>> = fields
                    .iter()
                    .filter(|f| !f.is_empty())
                    .map(|f| f.parse().ok())
                    .collect();
                if *generate {
                    let [Some(a), Some(b), step @ ..] = parsed.as_slice() else {
                        return Err(format!(
                            "line {line_no}: a GENERATE line is `first, last, step`"
                        ));
                    };
                    let step = match step {
                        [] => 1,
                        [Some(s)] if *s > 0 => *s,
                        _ => {
                            return Err(format!(
                                "line {line_no}: a GENERATE step is a positive whole number"
                            ))
                        }
                    };
                    if b < a {
                        return Err(format!("line {line_no}: GENERATE from {a} to {b} is empty"));
                    }
                    entry.ranges.push((*a, *b, step, line_no));
                } else {
                    for (f, p) in fields.iter().filter(|f| !f.is_empty()).zip(parsed) {
                        match p {
                            Some(i) => entry.ids.push((i, line_no)),
                            None => entry.sets.push((f.to_ascii_uppercase(), line_no)),
                        }
                    }
                }
            }
        }
    }
    if !pending.is_empty() {
        return Err(format!(
            "line {pending_line}: the element's node list never ends"
        ));
    }
    if !keyword_seen {
        return Err("not an Abaqus input file: no `*NODE` or `*ELEMENT` keyword".into());
    }
    let resolve = |sets: &BTreeMap<String, Listed>,
                   kind: &str,
                   lookup: &dyn Fn(u64) -> Option<u32>|
     -> Result<BTreeMap<String, Vec<u32>>, String> {
        let mut out = BTreeMap::new();
        for name in sets.keys() {
            let mut members = Vec::new();
            let mut stack = vec![name.clone()];
            let mut seen = vec![name.clone()];
            while let Some(s) = stack.pop() {
                let l = &sets[&s];
                let ranges = l.ranges.iter().flat_map(|&(a, b, step, line)| {
                    (a..=b)
                        .step_by(step.min(usize::MAX as u64) as usize)
                        .map(move |i| (i, line))
                });
                for (id, line) in l.ids.iter().copied().chain(ranges) {
                    members.push(lookup(id).ok_or_else(|| {
                        format!(
                            "line {line}: set {s} lists {kind} {id}, which the file does not give"
                        )
                    })?);
                }
                for (other, line) in &l.sets {
                    if !sets.contains_key(other) {
                        let known: Vec<&str> = sets.keys().map(String::as_str).collect();
                        return Err(format!(
                            "line {line}: set {s} names set `{other}`, which does not exist{}",
                            crate::suggest::did_you_mean(other, known.iter().copied())
                                .map(|d| format!(" (did you mean `{d}`?)"))
                                .unwrap_or_default()
                        ));
                    }
                    if !seen.contains(other) {
                        seen.push(other.clone());
                        stack.push(other.clone());
                    }
                }
            }
            out.insert(name.clone(), members);
        }
        Ok(out)
    };
    let elements = resolve(&elsets, "element", &|id| element_ids.get(&id).copied())?;
    let nodes = resolve(&nsets, "node", &|id| ids.get(id))?;
    for (name, members) in elements {
        mesh.groups
            .entry(name)
            .or_insert_with(Group::default)
            .elements = members;
    }
    for (name, members) in nodes {
        mesh.groups.entry(name).or_insert_with(Group::default).nodes = members;
    }
    Ok(mesh)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_generated_range_past_the_file_stops_at_its_first_missing_number() {
        // Found by the fuzzer: a range was expanded whole before its numbers were looked
        // up (10¹² of them would take 16 TB).
        let text = "*NODE\n1, 0, 0, 0\n*ELSET, ELSET=A, GENERATE\n1, 1000000000000, 1\n";
        let e = parse(text, 1.0).unwrap_err();
        assert!(e.contains("line 4: set A lists element 1"), "{e}");
    }
}
