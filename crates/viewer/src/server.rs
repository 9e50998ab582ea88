//! The loopback listener: one thread per connection (at most [`MAX_CONNECTIONS`] at a
//! time, 503 beyond), one request per connection, read and write timeouts, panics in a
//! handler caught and answered with 500. [`Stopper::stop`] ends the accept loop, and
//! [`Server::run`] returns once the requests in flight are answered.

use crate::app::App;
use crate::http::{self, Response};
use std::io::{self, BufReader};
use std::net::{Ipv4Addr, SocketAddr, TcpListener, TcpStream};
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::Arc;
use std::thread::JoinHandle;
use std::time::Duration;

/// Connections served at once; more are answered 503.
pub const MAX_CONNECTIONS: usize = 32;
/// How long a client may take to send its request head.
pub const READ_TIMEOUT: Duration = Duration::from_secs(10);

/// A bound, not yet running server.
pub struct Server {
    listener: TcpListener,
    app: Arc<App>,
    stop: Arc<AtomicBool>,
}

/// Stops a running [`Server`] from another thread (or a signal handler).
#[derive(Clone)]
pub struct Stopper {
    stop: Arc<AtomicBool>,
    addr: SocketAddr,
}

impl Stopper {
    /// Asks the accept loop to end (and wakes it with a connection of its own).
    pub fn stop(&self) {
        self.stop.store(true, Ordering::SeqCst);
        let _ = TcpStream::connect_timeout(&self.addr, Duration::from_secs(1));
    }
}

impl Server {
    /// Binds 127.0.0.1:`port` (0: a free port). Never any other interface.
    ///
    /// # Errors
    /// The port is taken (or not allowed).
    pub fn bind(app: App, port: u16) -> io::Result<Server> {
        let listener = TcpListener::bind((Ipv4Addr::LOCALHOST, port))?;
        let app = Arc::new(app);
        app.start_prefetch();
        Ok(Server {
            listener,
            app,
            stop: Arc::new(AtomicBool::new(false)),
        })
    }

    /// The bound address.
    ///
    /// # Errors
    /// The socket's.
    pub fn addr(&self) -> io::Result<SocketAddr> {
        self.listener.local_addr()
    }

    /// The page's address, token included.
    ///
    /// # Errors
    /// The socket's.
    pub fn url(&self) -> io::Result<String> {
        Ok(format!("http://{}/?t={}", self.addr()?, self.app.token()))
    }

    /// The state (tests, start-up work).
    pub fn app(&self) -> &Arc<App> {
        &self.app
    }

    /// A handle that stops [`Server::run`].
    ///
    /// # Errors
    /// The socket's.
    pub fn stopper(&self) -> io::Result<Stopper> {
        Ok(Stopper {
            stop: self.stop.clone(),
            addr: self.addr()?,
        })
    }

    /// Serves until stopped, then waits for the requests in flight.
    pub fn run(self) {
        let active = Arc::new(AtomicUsize::new(0));
        let mut threads: Vec<JoinHandle<()>> = Vec::new();
        for stream in self.listener.incoming() {
            if self.stop.load(Ordering::SeqCst) {
                break;
            }
            let Ok(stream) = stream else { continue };
            threads.retain(|t| !t.is_finished());
            if active.load(Ordering::SeqCst) >= MAX_CONNECTIONS {
                let mut s = stream;
                let _ = Response::error(503, "too many connections").write_to(&mut s, false);
                continue;
            }
            active.fetch_add(1, Ordering::SeqCst);
            let (app, mine) = (self.app.clone(), active.clone());
            let spawned = std::thread::Builder::new()
                .name("smcmr-view".into())
                .spawn(move || {
                    serve(&app, stream);
                    mine.fetch_sub(1, Ordering::SeqCst);
                });
            match spawned {
                Ok(t) => threads.push(t),
                Err(_) => {
                    active.fetch_sub(1, Ordering::SeqCst);
                }
            }
        }
        for t in threads {
            let _ = t.join();
        }
    }
}

/// One connection: read a request, answer it, close.
fn serve(app: &App, mut stream: TcpStream) {
    let _ = stream.set_read_timeout(Some(READ_TIMEOUT));
    let _ = stream.set_write_timeout(Some(Duration::from_secs(60)));
    let _ = stream.set_nodelay(true);
    let parsed = match stream.try_clone() {
        Ok(s) => http::read_request(&mut BufReader::new(s)),
        Err(e) => Err(http::Refusal {
            status: 500,
            msg: e.to_string(),
        }),
    };
    let (resp, head_only) = match parsed {
        Ok(req) => {
            let head = req.method == "HEAD";
            let r = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| app.handle(&req)))
                .unwrap_or_else(|_| Response::error(500, "internal error (a panic; see stderr)"));
            (r, head)
        }
        Err(r) => (Response::error(r.status, &r.msg), false),
    };
    let _ = resp.write_to(&mut stream, head_only);
    let _ = stream.shutdown(std::net::Shutdown::Both);
}
