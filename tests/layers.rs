//! The library's modules import only from the layers below their own
//! (src/lib.rs and docs/design.md give the order). Read from the sources:
//! every `crate::MODULE` outside comments and test modules.

use std::path::Path;

/// The layers from the bottom; a module may use those before it in this
/// list (modules of one layer are in the order they may use each other).
const ORDER: &[&[&str]] = &[
    &["error", "settings", "tuning", "files", "prefetch"],
    &["sampling", "geometry", "camera", "subdivision"],
    &["scene"],
    &["accel", "material", "light"],
    &["world"],
    &["integrator"],
    &["render"],
    &["io"],
    &["build", "compare", "merge"],
];

fn rank(module: &str) -> Option<usize> {
    ORDER
        .iter()
        .flat_map(|l| l.iter())
        .position(|m| *m == module)
}

/// Each `crate::MODULE` that `source` (a file of module `own`) uses from a
/// module that is not below it: (line, module).
fn upward(own: &str, source: &str) -> Vec<(usize, String)> {
    let own_rank = rank(own).unwrap_or_else(|| panic!("module {own} is not in ORDER"));
    let code = match source.find("#[cfg(test)]") {
        Some(i) => &source[..i],
        None => source,
    };
    let mut out = Vec::new();
    for (n, line) in code.lines().enumerate() {
        let line = match line.find("//") {
            Some(i) => &line[..i],
            None => line,
        };
        let mut rest = line;
        while let Some(i) = rest.find("crate::") {
            rest = &rest[i + 7..];
            let name: String = rest
                .chars()
                .take_while(|c| c.is_ascii_alphanumeric() || *c == '_')
                .collect();
            if let Some(r) = rank(&name) {
                if name != own && r > own_rank {
                    out.push((n + 1, name));
                }
            }
        }
    }
    out
}

fn sources(dir: &Path, out: &mut Vec<std::path::PathBuf>) {
    for e in std::fs::read_dir(dir).unwrap() {
        let p = e.unwrap().path();
        if p.is_dir() {
            sources(&p, out);
        } else if p.extension().is_some_and(|x| x == "rs") {
            out.push(p);
        }
    }
}

#[test]
fn every_module_imports_only_from_below() {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let mut files = Vec::new();
    sources(&src, &mut files);
    let mut found = Vec::new();
    let mut seen = std::collections::BTreeSet::new();
    for f in &files {
        let rel = f.strip_prefix(&src).unwrap();
        let top = rel.iter().next().unwrap().to_str().unwrap();
        let own = top.trim_end_matches(".rs");
        // The binary's own files sit above the library.
        if matches!(own, "lib" | "main" | "cli" | "heap") {
            continue;
        }
        seen.insert(own.to_string());
        for (line, m) in upward(own, &std::fs::read_to_string(f).unwrap()) {
            found.push(format!("{}:{line}: {own} uses {m}", rel.display()));
        }
    }
    assert!(
        found.is_empty(),
        "imports from above:\n{}",
        found.join("\n")
    );
    // Every module of the library is placed in a layer (a new one must be).
    let listed: std::collections::BTreeSet<String> = ORDER
        .iter()
        .flat_map(|l| l.iter())
        .map(|m| m.to_string())
        .collect();
    assert_eq!(seen, listed);
}

#[test]
fn the_check_sees_an_import_from_above() {
    let code = "use crate::geometry::Ray;\n// crate::build in a comment\nfn f() { crate::render::render(); }\n#[cfg(test)]\nuse crate::merge;";
    assert_eq!(upward("accel", code), vec![(3, "render".to_string())]);
    assert!(upward("render", code).is_empty());
}
