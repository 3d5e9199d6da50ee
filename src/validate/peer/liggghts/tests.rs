//! Tests of the parent module.

use super::*;

/// A binary given by path is found when it is a file; a missing one is `PeerMissing`
/// naming the peer, the path looked for and the hint.
#[test]
fn peer_binary_by_path_or_a_clear_error() {
    let dir = tempfile::tempdir().unwrap();
    let exe = dir.path().join("peer-code");
    std::fs::write(&exe, "").unwrap();
    assert_eq!(find_peer(Some(&exe), "BDEM_NO_SUCH_VAR", "x", "Peer", "hint").unwrap(), exe);
    let missing = dir.path().join("absent");
    match find_peer(Some(&missing), "BDEM_NO_SUCH_VAR", "x", "Peer", "apt-get install peer") {
        Err(ValidateError::PeerMissing { peer, binary, hint }) => {
            assert_eq!((peer.as_str(), hint.as_str()), ("Peer", "apt-get install peer"));
            assert_eq!(binary, missing.display().to_string());
        }
        other => panic!("expected PeerMissing, got {other:?}"),
    }
}

/// The dump parser reads the columns by name and every digit of %.17g.
#[test]
fn dump_is_parsed_at_full_precision() {
    let text = "ITEM: TIMESTEP\n0\nITEM: NUMBER OF ATOMS\n2\nITEM: BOX BOUNDS ff ff pp\n-1 1\n-1 1\n-1 1\n\
ITEM: ATOMS id x y vx vy fx fy \n2 2.2010000000000001e-05 0 -1 0 0.0064000000000010229 0 \n1 0 0 1 0 -0.0064000000000010229 0 \n";
    let t = parse_dump(text, 2).unwrap();
    assert_eq!(t.frames.len(), 1);
    assert_eq!(t.frames[0].pos[1].x, 2.201e-5);
    assert_eq!(t.frames[0].force[0].x, -0.006_400_000_000_001_023);
    assert_eq!(t.frames[0].vel[0].x, 1.0);
    assert!(parse_dump(&text.replace("\n2 2.2", "\n1 2.2"), 2).is_err());
}

/// Numbers are written in the shortest form that reads back to the same double.
#[test]
#[allow(clippy::excessive_precision)] // a long literal on purpose: the writer must find the short form
fn numbers_round_trip() {
    for v in [1.1016518238588209e-11, 2.2e-5, 0.1 + 0.2, 0.0, -1.0] {
        assert_eq!(num(v).parse::<Real>().unwrap(), v);
    }
}
