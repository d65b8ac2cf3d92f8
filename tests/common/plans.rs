//! Synthetic store plans, shared by `tests/plan_import.rs` and `benches/plan_import.rs`.

/// `n` gondolas of 12 m in rows of 25, 4 segments per face (8 footprints each), labelled
/// `"{face}{tag} {i} {k}"`: another `tag` changes every label.
pub fn gondolas(n: usize, tag: &str) -> String {
    let mut text = String::from("id,x,y,length_m,depth_m,angle_deg,front,back,aisle\n");
    for i in 0..n {
        let (col, row) = (i % 25, i / 25);
        let labels = |face: &str| {
            (1..=4)
                .map(|k| format!("{face}{tag} {i} {k}"))
                .collect::<Vec<_>>()
                .join("|")
        };
        text.push_str(&format!(
            "g{i},{},{},12,1.2,0,{},{},{row}\n",
            7.0 + 14.0 * col as f64,
            2.0 + 4.0 * row as f64,
            labels("front"),
            labels("back")
        ));
    }
    text
}
