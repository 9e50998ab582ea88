//! `smcmr view`: a loopback HTTP server and the page it serves (three.js, bundled and
//! embedded: no network at run time). Step 1 of each mesh comes from `pipeline` through
//! the cache; each K, method or clean-up change on the page re-runs step 2 only, through
//! the same stages as `smcmr segment`.
//!
//! [`http`] is a strict HTTP/1.1 request parser, [`app`] the routes and their checks,
//! [`server`] the listener. The page's source is in `web/` (`npm run build` rebuilds
//! `web/dist/viewer.js`, which is committed so that `cargo build` needs no Node.js).

pub mod app;
pub mod http;
pub mod server;

pub use app::{App, Config};
pub use server::{Server, Stopper};

/// A fresh token: 32 bytes of OS entropy, hex.
///
/// # Errors
/// The OS has no entropy to give.
pub fn new_token() -> Result<String, String> {
    let mut b = [0u8; 32];
    getrandom::fill(&mut b).map_err(|e| format!("no OS entropy for the token: {e}"))?;
    Ok(b.iter().map(|x| format!("{x:02x}")).collect())
}

/// Opens `url` with `xdg-open` when there is one; never fails (returns whether it tried).
pub fn open_browser(url: &str) -> bool {
    let found = std::env::var_os("PATH")
        .is_some_and(|p| std::env::split_paths(&p).any(|d| d.join("xdg-open").is_file()));
    if !found {
        return false;
    }
    let child = std::process::Command::new("xdg-open")
        .arg(url)
        .stdin(std::process::Stdio::null())
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .spawn();
    match child {
        Ok(mut c) => {
            // reap it in the background so it leaves no zombie
            std::thread::spawn(move || c.wait());
            true
        }
        Err(_) => false,
    }
}

/// Serves until Ctrl-C (SIGINT/SIGTERM): the first stops accepting and waits for the
/// requests in flight; a second exits at once.
///
/// # Errors
/// The signal handler cannot be installed.
pub fn run_until_interrupted(server: Server) -> Result<(), String> {
    let stopper = server.stopper().map_err(|e| e.to_string())?;
    let hits = std::sync::atomic::AtomicUsize::new(0);
    ctrlc::set_handler(move || {
        if hits.fetch_add(1, std::sync::atomic::Ordering::SeqCst) > 0 {
            std::process::exit(130);
        }
        eprintln!("smcmr view: stopping (Ctrl-C again to quit at once)");
        stopper.stop();
    })
    .map_err(|e| format!("cannot install the Ctrl-C handler: {e}"))?;
    server.run();
    Ok(())
}
