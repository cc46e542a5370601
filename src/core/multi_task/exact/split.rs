//! Independent groups of tasks for stages 2 and 3 of the joint program, when
//! every task is staffed. A task's candidates are cut where any plan using a
//! later robot is slower on the group than the known plan (see
//! [`super::Run::cuts`]); two groups whose cut candidates share no robot are
//! independent (every plan at least as good as the known one is a union of
//! such plans of the groups), so each is solved alone with its own, tighter
//! cut, and split again while that splits it.
use super::program::Fixed;
use super::{Run, TaskData};
use std::collections::HashMap;

/// The groups of `set` with their cuts.
pub(super) fn parts(run: &Run, set: Vec<usize>) -> Vec<(Vec<usize>, Vec<usize>)> {
    let cut = run.cuts(&set);
    let groups = components(run.tasks, &set, &cut);
    if groups.len() == 1 {
        return vec![(set, cut)];
    }
    groups.into_iter().flat_map(|g| parts(run, g)).collect()
}

/// The tasks of `set` joined when their cut candidates share a robot.
fn components(tasks: &[TaskData], set: &[usize], cut: &[usize]) -> Vec<Vec<usize>> {
    let mut parent: Vec<usize> = (0..set.len()).collect();
    fn root(parent: &mut [usize], mut i: usize) -> usize {
        while parent[i] != i {
            parent[i] = parent[parent[i]];
            i = parent[i];
        }
        i
    }
    let mut first: HashMap<usize, usize> = HashMap::new();
    for (j, &t) in set.iter().enumerate() {
        let d = &tasks[t];
        for &c in &d.ranks[..cut[j]] {
            let other = *first.entry(d.problem.source_index(c)).or_insert(j);
            let (a, b) = (root(&mut parent, j), root(&mut parent, other));
            parent[a] = b;
        }
    }
    let mut groups: Vec<Vec<usize>> = Vec::new();
    let mut index: HashMap<usize, usize> = HashMap::new();
    for (j, &t) in set.iter().enumerate() {
        let r = root(&mut parent, j);
        let g = *index.entry(r).or_insert_with(|| {
            groups.push(Vec::new());
            groups.len() - 1
        });
        groups[g].push(t);
    }
    groups
}

/// The stage constraints of a group: every one of its tasks staffed when the
/// group is not the whole wave, else the wave's proven levels.
pub(super) fn fixed_for(tasks: &[TaskData], set: &[usize], wave: &Fixed) -> Fixed {
    if set.len() == tasks.len() {
        return wave.clone();
    }
    let mut levels: Vec<(u32, usize)> = Vec::new();
    for &t in set {
        match levels.iter_mut().find(|l| l.0 == tasks[t].priority) {
            Some(l) => l.1 += 1,
            None => levels.push((tasks[t].priority, 1)),
        }
    }
    Fixed { levels, time: None }
}
