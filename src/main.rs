//! The `specula` program (feature `cli`); everything it does is in [`cli`].
#![deny(unsafe_code)]

mod cli;

fn main() {
    cli::main()
}
