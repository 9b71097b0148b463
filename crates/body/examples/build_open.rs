//! Builds the open default body assets from the anny 0.6.2 wheel:
//! `cargo run --release -p behave-body --example build_open -- <wheel> [out_dir]`.
fn main() {
    let mut args = std::env::args().skip(1);
    let Some(wheel) = args.next() else {
        eprintln!("usage: build_open <anny-0.6.2-py3-none-any.whl> [out_dir]");
        std::process::exit(2);
    };
    let out =
        args.next().unwrap_or_else(|| concat!(env!("CARGO_MANIFEST_DIR"), "/assets").to_string());
    match behave_body::open::build_from_wheel(wheel.as_ref(), out.as_ref()) {
        Ok(r) => println!("{}", serde_json::to_string_pretty(&r).unwrap_or_default()),
        Err(e) => {
            eprintln!("error: {e}");
            std::process::exit(1);
        }
    }
}
