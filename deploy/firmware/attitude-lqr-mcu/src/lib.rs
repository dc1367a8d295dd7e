//! The Crazyflie-side static library: re-exports the C entry point of
//! `attitude-lqr` (`flightstack_attitude_step`) and provides the panic
//! handler, which exists only in this MCU build.
#![no_std]

pub use attitude_lqr::ffi::flightstack_attitude_step;

#[panic_handler]
fn panic(_info: &core::panic::PanicInfo) -> ! {
    // A panic must never unwind into C; park the core so the firmware's
    // watchdog and supervisor take over.
    loop {
        core::hint::spin_loop();
    }
}
