//! The Crazyflie-side static library: re-exports the C entry points of
//! `attitude-lqr` (`flightstack_attitude_step`, the law;
//! `flightstack_setpoint_law`, which law flies a setpoint) and provides the
//! panic handler. Built for the MCU (the firmware links it) and for the host
//! (build-check.sh links the app's dispatch test with it); never linked
//! into a Rust program with std.
#![no_std]

pub use attitude_lqr::ffi::{flightstack_attitude_step, flightstack_setpoint_law};

#[panic_handler]
fn panic(_info: &core::panic::PanicInfo) -> ! {
    // A panic must never unwind into C; park the core so the firmware's
    // watchdog and supervisor take over.
    loop {
        core::hint::spin_loop();
    }
}
