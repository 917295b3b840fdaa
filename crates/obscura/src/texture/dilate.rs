//! Dilation (a "bake margin", Blender's *Margin* / Extend): grows the baked values of each UV
//! island outwards into the empty texels around it, so that bilinear filtering and mipmaps near
//! island borders blend in the island's own values instead of the background.
//!
//! Iterative and local: in each pass, every empty texel with at least one texel among its 8
//! neighbours that was filled before the pass takes the mean of those neighbours; `passes`
//! passes grow the islands by that many texels (in the chessboard metric). Where two islands
//! grow towards each other, the texel between them mixes both. Only the texels next to the
//! last pass's new ones are visited, so the cost is proportional to the area filled.

use super::Texel;

/// Dilates `values` (a `width × height` grid, row-major) by `passes` texels: texels marked
/// [`Texel::Background`] next to filled ones are filled and marked [`Texel::Dilated`].
/// Returns how many texels were filled. Sizes must agree (asserted in debug builds; with
/// inconsistent sizes nothing is done).
pub fn dilate(
    values: &mut [f32],
    texels: &mut [Texel],
    width: usize,
    height: usize,
    passes: u32,
) -> usize {
    let n = width * height;
    debug_assert!(values.len() == n && texels.len() == n);
    if values.len() != n || texels.len() != n || n == 0 {
        return 0;
    }
    let neighbours = |i: usize| {
        let (x, y) = ((i % width) as isize, (i / width) as isize);
        (-1isize..=1)
            .flat_map(move |dy| (-1isize..=1).map(move |dx| (x + dx, y + dy)))
            .filter(move |&(nx, ny)| {
                (nx, ny) != (x, y)
                    && (0..width as isize).contains(&nx)
                    && (0..height as isize).contains(&ny)
            })
            .map(move |(nx, ny)| ny as usize * width + nx as usize)
    };
    // The first front: empty texels next to filled ones (each once, in index order).
    let mut queued = vec![false; n];
    let mut front: Vec<usize> = Vec::new();
    for i in 0..n {
        if texels[i] == Texel::Background && neighbours(i).any(|j| texels[j] != Texel::Background) {
            queued[i] = true;
            front.push(i);
        }
    }
    let mut filled = 0;
    let mut updates: Vec<(usize, f32)> = Vec::new();
    for _ in 0..passes {
        if front.is_empty() {
            break;
        }
        // Compute the whole pass from the state before it, then apply it.
        updates.clear();
        for &i in &front {
            let (sum, count) = neighbours(i)
                .filter(|&j| texels[j] != Texel::Background)
                .fold((0.0f64, 0u32), |(s, c), j| (s + values[j] as f64, c + 1));
            debug_assert!(count > 0);
            if count > 0 {
                updates.push((i, (sum / count as f64) as f32));
            }
        }
        for &(i, v) in &updates {
            values[i] = v;
            texels[i] = Texel::Dilated;
        }
        filled += updates.len();
        front.clear();
        for &(i, _) in &updates {
            for j in neighbours(i) {
                if texels[j] == Texel::Background && !queued[j] {
                    queued[j] = true;
                    front.push(j);
                }
            }
        }
        front.sort_unstable();
    }
    filled
}

#[cfg(test)]
mod tests {
    use super::*;

    fn grid(w: usize, h: usize, baked: &[(usize, f32)]) -> (Vec<f32>, Vec<Texel>) {
        let mut v = vec![0.0; w * h];
        let mut t = vec![Texel::Background; w * h];
        for &(i, x) in baked {
            v[i] = x;
            t[i] = Texel::Inside;
        }
        (v, t)
    }

    #[test]
    fn one_pass_fills_exactly_the_eight_neighbours_with_their_mean() {
        // 5 × 5 with the centre baked at 0.5: one pass fills the 3 × 3 ring around it.
        let (mut v, mut t) = grid(5, 5, &[(12, 0.5)]);
        assert_eq!(dilate(&mut v, &mut t, 5, 5, 1), 8);
        for y in 0..5 {
            for x in 0..5 {
                let i = y * 5 + x;
                let ring = (1..4).contains(&x) && (1..4).contains(&y);
                assert_eq!(t[i] != Texel::Background, ring, "{x} {y}");
                if ring {
                    assert_eq!(v[i], 0.5);
                }
            }
        }
    }

    #[test]
    fn n_passes_grow_n_texels_in_the_chessboard_metric() {
        let (mut v, mut t) = grid(9, 9, &[(40, 1.0)]);
        dilate(&mut v, &mut t, 9, 9, 3);
        for (i, texel) in t.iter().enumerate() {
            let (x, y) = (i % 9, i / 9);
            let d = x.abs_diff(4).max(y.abs_diff(4));
            assert_eq!(*texel != Texel::Background, d <= 3, "{x} {y}");
        }
    }

    #[test]
    fn a_texel_between_two_islands_takes_the_mean_of_its_filled_neighbours() {
        // 3 × 1: [0.2, empty, 0.8] → the middle gets 0.5.
        let (mut v, mut t) = grid(3, 1, &[(0, 0.2), (2, 0.8)]);
        assert_eq!(dilate(&mut v, &mut t, 3, 1, 4), 1);
        assert!((v[1] - 0.5).abs() < 1e-7);
        assert_eq!(t[1], Texel::Dilated);
    }

    #[test]
    fn a_pass_reads_only_texels_filled_before_it() {
        // 4 × 1: [1, e, e, 0]: pass 1 fills both middles from one side each.
        let (mut v, mut t) = grid(4, 1, &[(0, 1.0), (3, 0.0)]);
        dilate(&mut v, &mut t, 4, 1, 1);
        assert_eq!(&v[..], &[1.0, 1.0, 0.0, 0.0]);
    }

    #[test]
    fn nothing_to_grow_from_or_zero_passes_changes_nothing() {
        let (mut v, mut t) = grid(4, 4, &[]);
        assert_eq!(dilate(&mut v, &mut t, 4, 4, 16), 0);
        let (mut v, mut t) = grid(4, 4, &[(5, 0.3)]);
        assert_eq!(dilate(&mut v, &mut t, 4, 4, 0), 0);
        assert_eq!(t.iter().filter(|&&x| x == Texel::Background).count(), 15);
    }
}
