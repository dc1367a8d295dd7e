//! `bridge`: the process; [`bridge::process`] says what it does.

fn main() -> anyhow::Result<()> {
    bridge::process::main()
}
