//! The `radio` process with no Crazyradio (or no SITL) to use: it fails at once, saying
//! so and how to check the udev rule. Dongle 7 stands for a missing one, so the
//! test behaves the same on a lab PC with a Crazyradio plugged in.

use std::process::Command;
use std::time::{Duration, Instant};

#[test]
fn without_a_crazyradio_the_process_fails_within_5_s_naming_the_udev_rule() {
    let started = Instant::now();
    let out = Command::new(env!("CARGO_BIN_EXE_radio"))
        .args(["--uri", "radio://7/80/2M/E7E7E7E7E7", "--connect-timeout-s", "4"])
        .env("FLIGHTSTACK_IOX_PREFIX", format!("radio_no_dongle_{}", std::process::id()))
        .env("RUST_BACKTRACE", "0")
        .output()
        .expect("run radio");
    let elapsed = started.elapsed();
    let stderr = String::from_utf8_lossy(&out.stderr).into_owned() + &String::from_utf8_lossy(&out.stdout);
    assert!(!out.status.success(), "{stderr}");
    assert!(elapsed < Duration::from_secs(5), "took {elapsed:?}");
    assert!(stderr.contains("no Crazyradio found") && stderr.contains("99-crazyflie.rules"), "{stderr}");
    assert!(!stderr.contains("panicked"), "{stderr}");
}

#[test]
fn with_nothing_listening_a_udp_link_fails_at_once_naming_the_sitl() {
    let port = std::net::UdpSocket::bind("127.0.0.1:0").unwrap().local_addr().unwrap().port();
    let started = Instant::now();
    let out = Command::new(env!("CARGO_BIN_EXE_radio"))
        .args(["--uri", &format!("udp://127.0.0.1:{port}"), "--connect-timeout-s", "30"])
        .env("FLIGHTSTACK_IOX_PREFIX", format!("radio_no_sitl_{}", std::process::id()))
        .output()
        .expect("run radio");
    let said = String::from_utf8_lossy(&out.stderr).into_owned();
    assert!(!out.status.success(), "{said}");
    // Refused at once, not after the 30 s connect timeout.
    assert!(started.elapsed() < Duration::from_secs(2), "took {:?}", started.elapsed());
    assert!(said.contains("no Crazyflie answered") && said.contains("sim-crazyflie"), "{said}");
}
