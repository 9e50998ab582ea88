//! When K parts are not achievable (fewer distinct points of u* than K), every clustering
//! method says so with the typed `Error::TooManyClusters` and a message that says why.

use cluster::Error;

/// u* of 6 vertices with two distinct points in 2 channels (e.g. a nearly constant SDF).
fn two_points() -> Vec<Vec<f64>> {
    vec![
        vec![0.5, 0.5, 0.5, 0.25, 0.25, 0.5],
        vec![1.0, 1.0, 1.0, 2.0, 2.0, 1.0],
    ]
}

#[test]
fn kmeans_optimal_1d_and_seeded_refuse_more_parts_than_distinct_values() {
    let ch = two_points();
    let want = Error::TooManyClusters { k: 4, distinct: 2 };
    assert_eq!(cluster::kmeans(&ch, 4, 3, 0).unwrap_err(), want);
    assert_eq!(cluster::optimal_1d(&ch[0], 4).unwrap_err(), want);
    assert_eq!(cluster::seeded(&ch, &[0, 1, 3, 5]).unwrap_err(), want);
    assert_eq!(
        want.to_string(),
        "u* has only 2 distinct values, cannot make 4 parts"
    );
    // exactly as many parts as distinct points is achievable, and gives them all
    assert_eq!(
        cluster::kmeans(&ch, 2, 3, 0).unwrap().labels,
        vec![0, 0, 0, 1, 1, 0]
    );
    assert_eq!(
        cluster::seeded(&ch, &[0, 3]).unwrap().labels,
        vec![0, 0, 0, 1, 1, 0]
    );
}

#[test]
fn a_constant_u_star_names_one_value() {
    let flat = vec![vec![0.7; 5]];
    let e = cluster::optimal_1d(&flat[0], 3).unwrap_err();
    assert_eq!(e, Error::TooManyClusters { k: 3, distinct: 1 });
    assert_eq!(
        e.to_string(),
        "u* has only 1 distinct value, cannot make 3 parts"
    );
    assert_eq!(
        cluster::seeded(&flat, &[0, 4]).unwrap_err(),
        Error::TooManyClusters { k: 2, distinct: 1 }
    );
}
