#!/usr/bin/env bash
# Keeps the shard archives of a study run over several device calls (and sessions) in one
# folder under git, and builds the study when every shard is done.
#
#   scripts/study-collect.sh [-s STORE] [-m DIR] [-b BDEM] FROM [FROM ...]
#
#   FROM      folders holding shard-I-of-N.tar.gz (scripts/gpu-study.sh's $OUT, e.g. the
#             files_at folder of a device call)
#   -s STORE  where the archives are kept (default docs/study/paper/shards); a device call
#             with GPU_STUDY_RESUME=STORE STUDY_SHARDS=auto goes on from there
#   -m DIR    where the study goes once every shard is done: `bdem study merge` of all
#             shards, of which DIR gets study.toml, results.csv, regression.json,
#             report.md, figures/ and sessions/ (not the per-run folders, which STORE's
#             archives hold; default: STORE's parent, docs/study/paper)
#   -b BDEM   the bdem binary (default: $BDEM, else target/release/bdem)
#
# An archive from FROM replaces the one in STORE only if it holds at least as many complete
# runs (a resumed shard only adds runs); every archive is unpacked and checked with `bdem
# study status --shard I/N` first, and written to STORE through a temporary name, so a
# bad or cut archive leaves STORE as it was. One shard count per STORE: an archive of
# another N is refused (shard I of 4 holds the runs of shards I and I + 4 of 8). Then it
# prints each shard's state and, when none has runs pending, merges all shards and writes
# the study into DIR; otherwise it prints the shards still to run.
# Exit status: 0 (merged, or shards still to run), 1 (an archive was bad or refused, or the
# merge failed), 2 (bad usage).
set -uo pipefail
STORE=docs/study/paper/shards
MERGE=""
BDEM="${BDEM:-target/release/bdem}"
usage() { sed -n '4,15p' "$0" >&2; exit 2; }
while [[ $# -gt 0 ]]; do
    case "$1" in
    -s) STORE="${2:?-s needs a folder}"; shift 2 ;;
    -m) MERGE="${2:?-m needs a folder}"; shift 2 ;;
    -b) BDEM="${2:?-b needs a binary}"; shift 2 ;;
    -h | --help) usage ;;
    -*) echo "study-collect: unknown option $1" >&2; usage ;;
    *) break ;;
    esac
done
[[ $# -ge 1 ]] || { echo "study-collect: no FROM folder given" >&2; usage; }
[[ -x "$BDEM" ]] || { echo "study-collect: -b $BDEM: not an executable bdem" >&2; exit 2; }
MERGE="${MERGE:-$(dirname "$STORE")}"
mkdir -p "$STORE"
work="$(mktemp -d /tmp/bdem-study-collect.XXXXXX)"
trap 'rm -rf "$work"' EXIT
rc=0

# The shard count already in STORE (empty if none).
store_n() {
    find "$STORE" -maxdepth 1 -name 'shard-*-of-*.tar.gz' -printf '%f\n' |
        sed -E 's/^shard-[0-9]+-of-([0-9]+)\.tar\.gz$/\1/' | sort -u
}
# "X Y Q" (complete, planned, pending) of archive $1 as shard $2/$3, unpacked into folder $4
# (default: a scratch folder), or nothing if unreadable.
counts() {
    local d="${4:-$work/check}"
    rm -rf "$d" && mkdir -p "$d"
    tar xzf "$1" -C "$d" 2>/dev/null || return 0
    "$BDEM" study status "$d" --shard "$2/$3" --counts 2>/dev/null | awk 'NF == 4 {print $1, $2, $4}'
}

for from in "$@"; do
    for f in "$from"/shard-*-of-*.tar.gz; do
        [[ -f "$f" ]] || continue
        name="$(basename "$f")"
        [[ "$name" =~ ^shard-([0-9]+)-of-([0-9]+)\.tar\.gz$ ]] || continue
        i="${BASH_REMATCH[1]}" n="${BASH_REMATCH[2]}"
        have="$(store_n)"
        if [[ -n "$have" && "$have" != "$n" ]]; then
            echo "study-collect: $f: shard count $n, but $STORE holds shards of $have; refused" >&2
            rc=1
            continue
        fi
        new="$(counts "$f" "$i" "$n")"
        if [[ -z "$new" ]]; then
            echo "study-collect: $f: cannot be unpacked or is not shard $i/$n of a study; refused" >&2
            rc=1
            continue
        fi
        old=""
        [[ -f "$STORE/$name" ]] && old="$(counts "$STORE/$name" "$i" "$n")"
        read -r nc np _ <<<"$new"
        if [[ -n "$old" && "${old%% *}" -gt "$nc" ]]; then
            echo "shard $i/$n: kept the stored archive (${old%% *} runs complete; $f has $nc)"
            continue
        fi
        cp "$f" "$STORE/.$name.tmp" && mv "$STORE/.$name.tmp" "$STORE/$name" ||
            { echo "study-collect: cannot write $STORE/$name" >&2; rc=1; continue; }
        echo "shard $i/$n: stored from $f ($nc of $np runs complete)"
    done
done

n="$(store_n)"
if [[ -z "$n" ]]; then
    echo "study-collect: no shard archive in $STORE" >&2
    exit 1
fi
if [[ "$(wc -l <<<"$n")" -gt 1 ]]; then
    echo "study-collect: $STORE holds shards of several counts ($(tr '\n' ' ' <<<"$n")); keep one" >&2
    exit 1
fi
todo=()
for i in $(seq 1 "$n"); do
    a="$STORE/shard-$i-of-$n.tar.gz"
    if [[ ! -f "$a" ]]; then
        echo "shard $i/$n: not run"
        todo+=("$i")
        continue
    fi
    # unpacked where the merge reads it
    c="$(counts "$a" "$i" "$n" "$work/shard-$i-of-$n")"
    read -r nc np nq <<<"${c:-0 ? ?}"
    echo "shard $i/$n: $nc of $np runs complete, $nq pending"
    [[ "$nq" == 0 ]] || todo+=("$i")
done
if [[ ${#todo[@]} -gt 0 ]]; then
    echo "to run: shards ${todo[*]} of $n (a device call with GPU_STUDY_RESUME=$STORE STUDY_N=$n STUDY_SHARDS=auto)"
    exit $rc
fi
# Merged in a temporary folder; into DIR go the study's tables, figures, report and session
# records, not the per-run folders (runs/, tens of MB at the paper size), which the
# archives in STORE hold.
"$BDEM" study merge "$work/merged" "$work"/shard-*-of-"$n" || exit 1
mkdir -p "$MERGE"
for x in study.toml results.csv regression.json report.md figures sessions; do
    [[ -e "$work/merged/$x" ]] || continue
    rm -rf "$MERGE/.$x.tmp" && cp -r "$work/merged/$x" "$MERGE/.$x.tmp" &&
        rm -rf "${MERGE:?}/$x" && mv "$MERGE/.$x.tmp" "$MERGE/$x" || { echo "study-collect: cannot write $MERGE/$x" >&2; rc=1; }
done
echo "study written to $MERGE (results.csv, regression.json, report.md, figures/, sessions/; the runs stay in $STORE)"
exit $rc
