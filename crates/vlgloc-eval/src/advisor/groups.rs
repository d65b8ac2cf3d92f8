//! [`LabelGroups`]: the population grouped by *label signature* (per camera, the labels the
//! map predicts) under one [`Labeling`], and the localizer's vision-only answer to any
//! observation from those groups alone ([`LabelGroups::ties`]).
//!
//! S(x) = Σ_i |L_i ∩ L̄_i(x)| depends on x only through its label signature, so every pose of
//! a group scores alike, and S of a group is the number of (camera, label) pairs of the
//! observation it contains. Inverted lists per (camera, label) count that for all groups
//! in time proportional to the lists of the observed labels; the paper's estimator is the
//! mean of the groups at the maximum (all of them when nothing observed matches). With a
//! perfect recognizer (L_i = L̄_i(x*)) the tied groups are exactly those whose signature
//! contains x*'s on every camera.
//!
//! The counting need not visit every list: a group that misses at most k of the observed
//! pairs is on one of the k + 1 shortest lists ([`LabelGroups::ties`]), and a supermarket's
//! `promotion` is on most groups' lists. The tied groups are summed in group order, so the
//! answer does not depend on how they were found.

use super::labeling::{Labeling, set_bit};
use super::modes::{CoarseGrid, ModeCounter};
use super::moments::Moments;
use super::signatures::FootprintSignatures;
use rayon::prelude::*;
use std::collections::HashMap;

/// What the vision-only localizer answers to one observation.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Ties {
    /// The tied poses (the estimate is their mean).
    pub moments: Moments,
    /// S at the maximum.
    pub score: u32,
    /// Modes of the tied positions ([`super::modes`]).
    pub modes: u32,
}

/// The population grouped by label signature, and the evaluation poses' label signatures.
pub struct LabelGroups {
    pub n_cameras: usize,
    pub n_labels: usize,
    /// Words per camera of a label set.
    pub words: usize,
    /// Per group: its moments and its (bin, poses).
    moments: Vec<Moments>,
    bins: Vec<Vec<(u32, u32)>>,
    /// Groups containing (camera, label): `postings[camera * n_labels + label]`.
    postings: Vec<Vec<u32>>,
    /// Per group, its label signature (`n_cameras * words` words).
    group_sigs: Vec<u64>,
    /// Every pose of the population: the answer when nothing observed matches.
    everything: Ties,
    /// Distinct label signatures of the evaluation poses (`n_cameras * words` words each).
    queries: Vec<u64>,
    /// Per evaluation pose, its query.
    pose_query: Vec<u32>,
    coarse: CoarseGrid,
}

/// Reusable buffers of [`LabelGroups::ties`], one per thread.
pub struct Scratch {
    counts: Vec<u16>,
    touched: Vec<u32>,
    tied: Vec<u32>,
    modes: ModeCounter,
}

impl LabelGroups {
    pub fn new(sigs: &FootprintSignatures, labeling: &Labeling) -> LabelGroups {
        let (c, w) = (sigs.n_cameras, labeling.words());
        let stride = c * w;
        // The label signature of every footprint signature.
        let label_sigs: Vec<u64> = (0..sigs.len())
            .into_par_iter()
            .flat_map_iter(|s| {
                let mut words = vec![0u64; stride];
                sigs.for_each_footprint(s, |cam, f| {
                    if let Some(l) = labeling.of_footprint[f.0 as usize] {
                        set_bit(&mut words[cam * w..(cam + 1) * w], l);
                    }
                });
                words
            })
            .collect();
        let sig = |s: usize| &label_sigs[s * stride..(s + 1) * stride];

        let mut group_of: HashMap<&[u64], u32> = HashMap::new();
        let mut moments: Vec<Moments> = vec![];
        let mut bins: Vec<Vec<(u32, u32)>> = vec![];
        let mut group_sigs: Vec<&[u64]> = vec![];
        for s in 0..sigs.len() {
            let m = sigs.moments(s);
            if m.is_empty() {
                continue;
            }
            let g = *group_of.entry(sig(s)).or_insert_with(|| {
                moments.push(Moments::default());
                bins.push(vec![]);
                group_sigs.push(sig(s));
                (moments.len() - 1) as u32
            }) as usize;
            moments[g].add(m);
            bins[g].extend_from_slice(sigs.bins(s));
        }
        bins.par_iter_mut().for_each(merge_bins);
        let n_labels = labeling.names.len();
        let mut postings = vec![vec![]; c * n_labels];
        for (g, words) in group_sigs.iter().enumerate() {
            for cam in 0..c {
                for l in super::labeling::bits(&words[cam * w..(cam + 1) * w]) {
                    postings[cam * n_labels + l as usize].push(g as u32);
                }
            }
        }
        let group_sigs: Vec<u64> = group_sigs.concat();
        let mut all = Moments::default();
        for m in &moments {
            all.add(m);
        }
        let mut counter = ModeCounter::new(&sigs.coarse);
        for b in &bins {
            for &(cell, n) in b {
                counter.add(cell, n);
            }
        }
        let everything = Ties {
            moments: all,
            score: 0,
            modes: counter.count(&sigs.coarse),
        };

        let mut query_of: HashMap<&[u64], u32> = HashMap::new();
        let mut queries: Vec<u64> = vec![];
        let pose_query = (0..sigs.poses())
            .map(|k| {
                let s = sig(sigs.pose_signature(k));
                *query_of.entry(s).or_insert_with(|| {
                    queries.extend_from_slice(s);
                    (queries.len() / stride - 1) as u32
                })
            })
            .collect();
        LabelGroups {
            n_cameras: c,
            n_labels,
            words: w,
            moments,
            bins,
            postings,
            group_sigs,
            everything,
            queries,
            pose_query,
            coarse: sigs.coarse.clone(),
        }
    }

    pub fn groups(&self) -> usize {
        self.moments.len()
    }

    pub fn scratch(&self) -> Scratch {
        Scratch {
            counts: vec![0; self.moments.len()],
            touched: vec![],
            tied: vec![],
            modes: ModeCounter::new(&self.coarse),
        }
    }

    /// Distinct label signatures among the evaluation poses.
    pub fn queries(&self) -> usize {
        self.queries.len() / (self.n_cameras * self.words)
    }

    /// Label signature `q` (camera after camera, [`Self::words`] words each).
    pub fn query(&self, q: usize) -> &[u64] {
        let stride = self.n_cameras * self.words;
        &self.queries[q * stride..(q + 1) * stride]
    }

    /// The query of evaluation pose `k`.
    pub fn pose_query(&self, k: usize) -> usize {
        self.pose_query[k] as usize
    }

    /// The vision-only localizer's tie set for `observed` (per camera the reported labels,
    /// as a label signature), with its modes when `with_modes`.
    ///
    /// A group that misses at most k of the m observed pairs is on all but k of their lists,
    /// so on one of the k + 1 shortest: the lists are taken shortest first, each new
    /// group's pairs counted once on its signature, until the best count found is at least
    /// m − k — then no group off those lists can beat it.
    pub fn ties(&self, observed: &[u64], with_modes: bool, s: &mut Scratch) -> Ties {
        let stride = self.n_cameras * self.words;
        let mut lists = self.observed_lists(observed);
        lists.sort_by_key(|l| l.len());
        let m = lists.len();
        let mut best = 0u16;
        for (k, list) in lists.iter().enumerate() {
            for &g in list.iter() {
                let c = &mut s.counts[g as usize];
                if *c == 0 {
                    let sig = &self.group_sigs[g as usize * stride..(g as usize + 1) * stride];
                    *c = sig
                        .iter()
                        .zip(observed)
                        .map(|(g, o)| (g & o).count_ones() as u16)
                        .sum();
                    best = best.max(*c);
                    s.touched.push(g);
                }
            }
            if best as usize + k >= m {
                break;
            }
        }
        self.tied(best, with_modes, s)
    }

    /// The tie set by counting, for every group, the observed pairs it contains: what
    /// [`Self::ties`] gives in every case (the reference it is tested against).
    pub fn ties_by_count(&self, observed: &[u64], with_modes: bool, s: &mut Scratch) -> Ties {
        let mut best = 0;
        for list in self.observed_lists(observed) {
            for &g in list {
                let c = &mut s.counts[g as usize];
                if *c == 0 {
                    s.touched.push(g);
                }
                *c += 1;
                best = best.max(*c);
            }
        }
        self.tied(best, with_modes, s)
    }

    /// The lists of the observed (camera, label) pairs.
    fn observed_lists(&self, observed: &[u64]) -> Vec<&[u32]> {
        let w = self.words;
        (0..self.n_cameras)
            .flat_map(|cam| {
                super::labeling::bits(&observed[cam * w..(cam + 1) * w])
                    .map(move |l| self.postings[cam * self.n_labels + l as usize].as_slice())
            })
            .collect()
    }

    /// The groups of `s.touched` whose count is `best`, summed in group order (so the
    /// sums do not depend on the order they were found in); clears the scratch.
    fn tied(&self, best: u16, with_modes: bool, s: &mut Scratch) -> Ties {
        if best == 0 {
            for &g in &s.touched {
                s.counts[g as usize] = 0;
            }
            s.touched.clear();
            return self.everything;
        }
        s.tied.clear();
        for &g in &s.touched {
            if s.counts[g as usize] == best {
                s.tied.push(g);
            }
            s.counts[g as usize] = 0;
        }
        s.touched.clear();
        s.tied.sort_unstable();
        let mut moments = Moments::default();
        for &g in &s.tied {
            moments.add(&self.moments[g as usize]);
            if with_modes {
                for &(cell, n) in &self.bins[g as usize] {
                    s.modes.add(cell, n);
                }
            }
        }
        Ties {
            moments,
            score: best as u32,
            modes: if with_modes {
                s.modes.count(&self.coarse)
            } else {
                0
            },
        }
    }
}

/// Sort (bin, count) pairs by bin and add the counts of equal bins.
fn merge_bins(b: &mut Vec<(u32, u32)>) {
    b.sort_unstable_by_key(|p| p.0);
    let mut w = 0;
    for r in 0..b.len() {
        if w > 0 && b[w - 1].0 == b[r].0 {
            b[w - 1].1 += b[r].1;
        } else {
            b[w] = b[r];
            w += 1;
        }
    }
    b.truncate(w);
}
