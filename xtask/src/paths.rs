//! Where the commands write by default: the workspace's `target/` folder, whatever the current
//! directory (a path given on the command line is taken as given, relative to the current
//! directory).

use std::path::{Path, PathBuf};

/// `target/<name>` in the workspace root (the parent of this crate's manifest folder).
pub fn default_out(name: &str) -> PathBuf {
    let xtask = Path::new(env!("CARGO_MANIFEST_DIR"));
    xtask.parent().unwrap_or(xtask).join("target").join(name)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_default_lies_in_the_workspace_target_folder() {
        let out = default_out("reproduce");
        assert!(out.ends_with("target/reproduce"), "{}", out.display());
        // The workspace root is the folder that holds the top-level Cargo.toml and xtask/.
        let root = out.parent().and_then(Path::parent).unwrap();
        assert!(root.join("Cargo.toml").is_file(), "{}", root.display());
        assert!(root.join("xtask").is_dir(), "{}", root.display());
    }
}
