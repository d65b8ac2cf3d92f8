//! Issue 36, item 6: `deploy/vlgloc.service` runs `vlgloc serve` for a store. It must be a
//! unit `systemd-analyze verify` accepts without a word, start the server with flags it
//! knows, keep every secret off command lines (they come from the environment file,
//! `deploy/vlgloc.env.example`), refuse to start without an edit token, and stop the server
//! gracefully with its `KillSignal`.

#![cfg(unix)]

use std::collections::BTreeMap;
use std::io::{Read, Write};
use std::net::TcpStream;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

const UNIT_BINARY: &str = "/usr/local/bin/vlgloc";
const UNIT_ENV_FILE: &str = "/etc/vlgloc/vlgloc.env";
const SECRETS: [&str; 3] = ["VLGLOC_EDIT_TOKEN", "VLGLOC_LABEL_TOKEN", "OPENAI_API_KEY"];

fn deploy_file(name: &str) -> String {
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("deploy")
        .join(name);
    std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

/// The unit's `Key=value` lines as (section, key, value), in order.
fn directives(unit: &str) -> Vec<(String, String, String)> {
    let mut section = String::new();
    let mut out = vec![];
    for line in unit.lines().map(str::trim) {
        if line.is_empty() || line.starts_with('#') || line.starts_with(';') {
            continue;
        }
        assert!(
            !line.ends_with('\\'),
            "keep each line of the unit whole (this test reads no continuation lines): {line}"
        );
        if let Some(name) = line.strip_prefix('[').and_then(|l| l.strip_suffix(']')) {
            section = name.to_string();
            continue;
        }
        let (key, value) = line
            .split_once('=')
            .unwrap_or_else(|| panic!("not a Key=value line: {line}"));
        out.push((section.clone(), key.trim().into(), value.trim().into()));
    }
    out
}

fn service(unit: &str, key: &str) -> Vec<String> {
    directives(unit)
        .into_iter()
        .filter(|(s, k, _)| s == "Service" && k == key)
        .map(|(_, _, v)| v)
        .collect()
}

fn one(unit: &str, key: &str) -> String {
    let values = service(unit, key);
    assert_eq!(values.len(), 1, "{key}= once in [Service]: {values:?}");
    values[0].clone()
}

/// The example environment file's assignments (systemd's `VAR=value` lines).
fn env_example() -> BTreeMap<String, String> {
    deploy_file("vlgloc.env.example")
        .lines()
        .map(str::trim)
        .filter(|l| !l.is_empty() && !l.starts_with('#'))
        .map(|l| {
            let (k, v) = l
                .split_once('=')
                .unwrap_or_else(|| panic!("not VAR=value: {l}"));
            assert!(
                !v.contains(['"', '\'']),
                "this test reads unquoted values only: {l}"
            );
            (k.trim().to_string(), v.trim().to_string())
        })
        .collect()
}

/// `vlgloc serve`'s arguments as systemd passes them: `ExecStart` split at whitespace (it
/// has no quotes), `$VLGLOC_SERVE_ARGS` split into words from `env`.
fn serve_args(unit: &str, env: &BTreeMap<String, String>) -> Vec<String> {
    let start = one(unit, "ExecStart");
    assert!(
        !start.contains(['"', '\'']),
        "ExecStart without quotes: {start}"
    );
    let mut words = start.split_whitespace();
    assert_eq!(words.next(), Some(UNIT_BINARY), "{start}");
    assert_eq!(words.next(), Some("serve"), "{start}");
    let mut args = vec![];
    for w in words {
        match w.strip_prefix('$') {
            Some(var) => {
                let value = env.get(var).unwrap_or_else(|| {
                    panic!("ExecStart uses ${var}, which the example environment file does not set")
                });
                args.extend(value.split_whitespace().map(String::from));
            }
            None => args.push(w.to_string()),
        }
    }
    args
}

fn flags(args: &[String]) -> Vec<String> {
    args.iter()
        .filter(|a| a.starts_with("--"))
        .map(|a| a.split('=').next().unwrap().to_string())
        .collect()
}

#[test]
fn systemd_analyze_verify_is_clean() {
    let Ok(version) = Command::new("systemd-analyze").arg("--version").output() else {
        eprintln!(
            "skipping systemd-analyze verify: no systemd-analyze on PATH (Debian package `systemd`; .ci/run installs it)"
        );
        return;
    };
    assert!(version.status.success(), "systemd-analyze --version failed");
    // The unit as installed, but with the binary and the environment file that exist here
    // (verify checks that ExecStart's binary is executable).
    let dir = tempfile::tempdir().unwrap();
    let env_file = dir.path().join("vlgloc.env");
    std::fs::write(&env_file, deploy_file("vlgloc.env.example")).unwrap();
    let unit = deploy_file("vlgloc.service");
    assert!(unit.contains(&format!("ExecStart={UNIT_BINARY} ")));
    assert!(unit.contains(&format!("EnvironmentFile={UNIT_ENV_FILE}\n")));
    let unit = unit
        .replace(
            &format!("ExecStart={UNIT_BINARY} "),
            &format!("ExecStart={} ", env!("CARGO_BIN_EXE_vlgloc")),
        )
        .replace(
            &format!("EnvironmentFile={UNIT_ENV_FILE}\n"),
            &format!("EnvironmentFile={}\n", env_file.display()),
        );
    let path = dir.path().join("vlgloc.service");
    std::fs::write(&path, unit).unwrap();
    let out = Command::new("systemd-analyze")
        .args(["verify", "--man=no"])
        .arg(&path)
        .output()
        .unwrap();
    let said = format!(
        "{}{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    // Only what it says about this unit (not about other units of the host).
    let about: Vec<&str> = said.lines().filter(|l| l.contains("vlgloc")).collect();
    assert!(
        out.status.success() && about.is_empty(),
        "systemd-analyze verify {}: {:?}\n{}",
        path.display(),
        out.status,
        said
    );
}

#[test]
fn the_unit_passes_known_flags_and_no_secret_on_a_command_line() {
    let unit = deploy_file("vlgloc.service");
    let env = env_example();
    let help = Command::new(env!("CARGO_BIN_EXE_vlgloc"))
        .args(["serve", "--help"])
        .output()
        .unwrap();
    assert!(help.status.success());
    let help = String::from_utf8(help.stdout).unwrap();
    let args = serve_args(&unit, &env);
    let flags = flags(&args);
    assert!(flags.contains(&"--maps".to_string()), "{args:?}");
    for flag in &flags {
        assert!(
            [" ", "\n", "="]
                .iter()
                .any(|end| help.contains(&format!("{flag}{end}"))),
            "the unit passes {flag}, which `vlgloc serve --help` does not list"
        );
    }
    // The tokens reach the server through its environment, which these flags read.
    for var in ["VLGLOC_EDIT_TOKEN", "VLGLOC_LABEL_TOKEN"] {
        assert!(help.contains(&format!("[env: {var}")), "{var} in --help");
    }
    assert!(
        !flags.iter().any(|f| f.ends_with("-token")),
        "a token on the command line: {args:?}"
    );
    // Neither systemd nor a shell may put a secret's value on a command line: every Exec
    // line names the variables only escaped (`$$VAR`, which systemd passes on as `$VAR`).
    for key in [
        "ExecStartPre",
        "ExecStart",
        "ExecStartPost",
        "ExecReload",
        "ExecStop",
    ] {
        for line in service(&unit, key) {
            let unescaped = line.replace("$$", "");
            for var in SECRETS {
                assert!(
                    !unescaped.contains(&format!("${var}"))
                        && !unescaped.contains(&format!("${{{var}}}")),
                    "{key}= would put the value of {var} on a command line: {line}"
                );
            }
        }
    }
    assert_eq!(one(&unit, "EnvironmentFile"), UNIT_ENV_FILE);
    assert!(
        env.get("VLGLOC_EDIT_TOKEN").is_some_and(|t| !t.is_empty())
            && env.get("VLGLOC_LABEL_TOKEN") != env.get("VLGLOC_EDIT_TOKEN"),
        "the example sets an edit token and a different label token"
    );
    for (k, v) in [
        ("User", "vlgloc"),
        ("ProtectSystem", "strict"),
        ("NoNewPrivileges", "yes"),
        ("PrivateTmp", "yes"),
        ("Restart", "on-failure"),
    ] {
        assert_eq!(one(&unit, k), v, "{k}=");
    }
}

/// `ExecStartPre`'s shell command, as systemd runs it (`$$` unescaped).
fn start_check(unit: &str) -> String {
    let pre = one(unit, "ExecStartPre");
    let script = pre
        .strip_prefix("/bin/sh -c '")
        .and_then(|s| s.strip_suffix('\''))
        .unwrap_or_else(|| panic!("ExecStartPre=/bin/sh -c '…': {pre}"));
    script.replace("$$", "$")
}

#[test]
fn the_unit_does_not_start_without_an_edit_token() {
    let check = start_check(&deploy_file("vlgloc.service"));
    let run = |token: Option<&str>| {
        let mut cmd = Command::new("/bin/sh");
        cmd.args(["-c", &check]).env_remove("VLGLOC_EDIT_TOKEN");
        if let Some(t) = token {
            cmd.env("VLGLOC_EDIT_TOKEN", t);
        }
        cmd.output().unwrap()
    };
    let without = run(None);
    assert!(!without.status.success());
    assert!(String::from_utf8_lossy(&without.stderr).contains("VLGLOC_EDIT_TOKEN"));
    assert!(!run(Some("")).status.success());
    assert!(run(Some("a-token")).status.success());
}

fn get(addr: &str, host: &str, path: &str) -> Option<String> {
    let mut s = TcpStream::connect(addr).ok()?;
    s.set_read_timeout(Some(Duration::from_secs(5))).ok()?;
    let req = format!("GET {path} HTTP/1.1\r\nHost: {host}\r\nConnection: close\r\n\r\n");
    s.write_all(req.as_bytes()).ok()?;
    let mut out = String::new();
    s.read_to_string(&mut out).ok()?;
    Some(out)
}

#[test]
fn the_unit_command_serves_with_the_example_environment_and_stops_on_its_kill_signal() {
    let unit = deploy_file("vlgloc.service");
    let env = env_example();
    let tmp = tempfile::tempdir().unwrap();
    let at = |p: &str| tmp.path().join(p.trim_start_matches('/'));
    let port = std::net::TcpListener::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port();
    let addr = format!("127.0.0.1:{port}");
    // The unit's paths under a temporary root, its address on a free port.
    let mut args = serve_args(&unit, &env);
    for i in 0..args.len() {
        if i > 0 && args[i - 1] == "--addr" {
            assert_eq!(args[i], "127.0.0.1:8080", "behind the proxy, on loopback");
            args[i] = addr.clone();
        } else if args[i].starts_with('/') {
            let p: PathBuf = at(&args[i]);
            std::fs::create_dir_all(&p).unwrap();
            args[i] = p.display().to_string();
        }
    }
    let web = args[args.iter().position(|a| a == "--web").unwrap() + 1].clone();
    std::fs::write(Path::new(&web).join("index.html"), "<!doctype html>").unwrap();
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_vlgloc"));
    cmd.arg("serve")
        .args(&args)
        .env_clear()
        .env("PATH", std::env::var_os("PATH").unwrap_or_default())
        .env("HOME", tmp.path())
        .envs(&env)
        .stdout(Stdio::null())
        .stderr(Stdio::piped());
    for assignment in one(&unit, "Environment").split_whitespace() {
        let (k, v) = assignment.split_once('=').unwrap();
        cmd.env(k, at(v));
    }
    let mut child = cmd.spawn().unwrap();
    let stderr = child.stderr.take().unwrap();
    let log = std::thread::spawn(move || {
        let mut s = String::new();
        let _ = std::io::BufReader::new(stderr).read_to_string(&mut s);
        s
    });
    let t = Instant::now();
    let health = loop {
        if let Some(r) = get(&addr, &addr, "/healthz").filter(|r| r.starts_with("HTTP/1.1 200")) {
            break r;
        }
        if t.elapsed() > Duration::from_secs(30) || child.try_wait().unwrap().is_some() {
            let _ = child.kill();
            panic!("vlgloc serve did not come up: {}", log.join().unwrap());
        }
        std::thread::sleep(Duration::from_millis(30));
    };
    assert!(health.contains("\"ok\""), "{health}");
    // The proxy's public name (--allowed-host in the example) is answered, and map changes
    // need the token from the environment file.
    let host = &args[args.iter().position(|a| a == "--allowed-host").unwrap() + 1];
    let auth = get(&addr, host, "/api/auth").unwrap();
    assert!(auth.starts_with("HTTP/1.1 200"), "{auth}");
    assert!(auth.contains("\"token_required\":true"), "{auth}");
    // systemd stops it with KillSignal=; the server finishes and exits 0 on it.
    let signal = match one(&unit, "KillSignal").as_str() {
        "SIGINT" => libc::SIGINT,
        "SIGTERM" => libc::SIGTERM,
        other => panic!("KillSignal={other}"),
    };
    // SAFETY: a plain kill(2) of the child this test started.
    assert_eq!(unsafe { libc::kill(child.id() as i32, signal) }, 0);
    let t = Instant::now();
    let status = loop {
        if let Some(s) = child.try_wait().unwrap() {
            break s;
        }
        if t.elapsed() > Duration::from_secs(20) {
            let _ = child.kill();
            panic!("vlgloc serve did not stop within 20 s of its KillSignal");
        }
        std::thread::sleep(Duration::from_millis(20));
    };
    let log = log.join().unwrap();
    assert!(
        status.success(),
        "vlgloc serve did not stop gracefully on its KillSignal: {status:?}\n{log}"
    );
    assert!(log.contains("map changes need the edit token"), "{log}");
    for var in SECRETS {
        if let Some(secret) = env.get(var) {
            assert!(!log.contains(secret.as_str()), "{var} in the log");
        }
    }
}
