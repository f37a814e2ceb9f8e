//! The `weld` command line: `render` (the default), `scenes`, `report`, `compare` and
//! `bench`.
//!
//! The front end is a client of the library like any other: it parses options into the
//! library's settings ([`cli::options`]), runs renders through [`weld::render`], and
//! writes images through [`weld::image_io`]. `bench`, `report` and `compare` (timings,
//! ray casting alone, comparison pages) are front-end tools; the library never needs
//! them. The HTML pages live in [`pages`], the small text helpers the subcommands share
//! in [`text`].

mod bench;
mod cli;
mod compare;
mod denoise;
mod pages;
mod progress;
mod ray_bench;
mod report;
mod text;

fn main() -> std::process::ExitCode {
    cli::main()
}
