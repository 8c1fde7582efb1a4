//! Converts a LAS or LAZ file to COPC with `copc_writer.rs`, for measuring zedi's bounded COPC
//! reads (docs/formats.md): `cargo run --release --example make-copc -- IN.las OUT.copc.laz
//! [MAX_NODE_POINTS]`. Every point keeps its coordinates (the input's scales and offsets),
//! intensity, returns, classification and colour; the order changes to the octree's.

#[path = "copc_writer.rs"]
mod copc_writer;

use std::path::PathBuf;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let [input, output, rest @ ..] = args.as_slice() else {
        return Err("usage: make-copc IN.las|IN.laz OUT.copc.laz [MAX_NODE_POINTS]".into());
    };
    let mut opts = copc_writer::CopcOptions::default();
    if let Some(m) = rest.first() {
        opts.max_node_points = m.parse()?;
    }
    let mut reader = las::Reader::from_path(input)?;
    let header = reader.header().clone();
    let rgb = header.point_format().has_color;
    let transforms = *header.transforms();
    let data = reader.read_all()?;
    let records = copc_writer::records_of(data.points(), rgb, &transforms)?;
    drop(data);
    let w = copc_writer::write_copc(
        &PathBuf::from(output),
        &records,
        if rgb { 7 } else { 6 },
        transforms,
        &opts,
    )?;
    println!(
        "{output}: {} points in {} nodes, depth {}",
        w.points, w.nodes, w.depth
    );
    Ok(())
}
