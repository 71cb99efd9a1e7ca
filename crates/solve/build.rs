//! Tells the wrapper which SUNDIALS major version it is compiled against: the bundled build is
//! SUNDIALS 7; a system build (`system-sundials`) is read from its `sundials_config.h`.
//! SUNDIALS 6 reports errors through a per-integrator handler, 7 through the context, so the
//! wrapper needs to know (`cfg(sundials6)`). sundials-sys knows too, but its cfg is its own.

use std::path::PathBuf;

fn main() {
    println!("cargo::rustc-check-cfg=cfg(sundials6)");
    println!("cargo:rerun-if-env-changed=SUNDIALS_INCLUDE_DIR");
    let bundled = std::env::var_os("CARGO_FEATURE_BUNDLED_SUNDIALS").is_some();
    let system = std::env::var_os("CARGO_FEATURE_SYSTEM_SUNDIALS").is_some();
    if bundled {
        return; // sundials-sys builds its sources (SUNDIALS 7) whenever build_libraries is on
    }
    if !system {
        panic!("circuitc-solve needs one of the features `bundled-sundials` (default) or `system-sundials`");
    }
    let mut dirs: Vec<PathBuf> = std::env::var_os("SUNDIALS_INCLUDE_DIR").map(PathBuf::from).into_iter().collect();
    dirs.extend(["/usr/local/include", "/usr/include"].map(PathBuf::from));
    for d in dirs {
        let config = d.join("sundials/sundials_config.h");
        let Ok(text) = std::fs::read_to_string(&config) else {
            continue;
        };
        println!("cargo:rerun-if-changed={}", config.display());
        let major = text.lines().find_map(|l| l.trim().strip_prefix("#define SUNDIALS_VERSION_MAJOR")).map(str::trim);
        match major {
            Some("6") => println!("cargo:rustc-cfg=sundials6"),
            Some("7") => {}
            other => panic!("{}: SUNDIALS major version {other:?}; circuitc-solve supports 6 and 7", config.display()),
        }
        return;
    }
    panic!(
        "feature `system-sundials`: no sundials/sundials_config.h under SUNDIALS_INCLUDE_DIR, /usr/local/include \
         or /usr/include; install the system's SUNDIALS (Debian: apt-get install libsundials-dev)"
    );
}
