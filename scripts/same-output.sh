#!/usr/bin/env bash
# Behaviour check for refactors: runs the CLI commands below with the release binary of a base
# revision and with the working tree's, and diffs what they print (stdout, stderr, exit code and
# the files they write), with wall-clock times masked. Both binaries are built on this machine, so
# the comparison is exact: no digit may move.
#
#   scripts/same-output.sh [BASE_REV]     (default: origin/main, else main)
#
# Exit 0 when every output is identical; otherwise the diffs are printed and the exit code is 1.
set -euo pipefail
cd "$(dirname "$0")/.."
base=${1:-$(git rev-parse --verify -q origin/main || git rev-parse main)}
work=target/same-output
rev=$(git rev-parse --short "$base")
mkdir -p "$work/bin"
rm -rf "$work/base" "$work/new"
# The base binary is built once per revision (in a temporary worktree, sharing the target dir so
# that its dependencies are reused) and kept in $work/bin.
if [[ ! -x "$work/bin/$rev/granfit" ]]; then
    rm -rf "$work/base-src"
    git worktree add --detach "$work/base-src" "$base" >/dev/null
    trap 'git worktree remove --force "$work/base-src" >/dev/null 2>&1 || true' EXIT
    (cd "$work/base-src" && CARGO_TARGET_DIR="$PWD/../../../target" cargo build --release --quiet --bin granfit)
    mkdir -p "$work/bin/$rev"
    cp target/release/granfit "$work/bin/$rev/granfit"
fi
cargo build --release --quiet --bin granfit
mkdir -p "$work/bin/new"
cp target/release/granfit "$work/bin/new/granfit"

# Wall-clock fields: the `ms` column of `fit` and JSON "seconds".
mask() {
    sed -E -e 's/"seconds": [0-9.e+-]+/"seconds": T/g' \
        -e 's/ scan in [0-9]+\.[0-9]+ s / scan in T s /' \
        -e 's/^(.* (converged|max-iter|stalled) +[0-9]+ +[0-9]+) +[0-9]+\.[0-9]+$/\1 T/' "$1"
}

# Every run writes to the same folder ($work/out), so that paths in the outputs agree; the
# results are then moved to $2.
run_all() {
    local bin=$1 dest=$2 out=$work/out
    rm -rf "$out" "$dest"
    mkdir -p "$out/files"
    local n=0
    while IFS= read -r line; do
        [[ -z "$line" || "$line" == \#* ]] && continue
        n=$((n + 1))
        local cmd=${line//@OUT@/$out/files}
        set +e
        (eval "\"$bin\" $cmd") >"$out/$n.stdout" 2>"$out/$n.stderr"
        echo $? >"$out/$n.rc"
        set -e
        echo "$line" >"$out/$n.cmd"
    done < scripts/same-output/commands
    mv "$out" "$dest"
}

run_all "$PWD/$work/bin/$rev/granfit" "$work/base"
run_all "$PWD/$work/bin/new/granfit" "$work/new"

status=0
for f in "$work"/base/*.stdout "$work"/base/*.stderr "$work"/base/*.rc; do
    g="$work/new/$(basename "$f")"
    if ! diff -u <(mask "$f") <(mask "$g") >"$work/diff.txt"; then
        echo "== differs: $(cat "${f%.*}.cmd") ($(basename "$f"))"
        head -40 "$work/diff.txt"
        status=1
    fi
done
# Files the commands wrote (CSV, JSON, figures' data); images are compared as bytes.
while IFS= read -r -d '' f; do
    rel=${f#"$work"/base/files/}
    g="$work/new/files/$rel"
    if [[ ! -e "$g" ]]; then
        echo "== missing in the new run: $rel"; status=1
    elif ! diff -u <(mask "$f") <(mask "$g") >"$work/diff.txt"; then
        echo "== differs: $rel"; head -40 "$work/diff.txt"; status=1
    fi
done < <(find "$work/base/files" -type f -print0)
n=$(ls "$work"/base/*.cmd | wc -l)
if [[ $status == 0 ]]; then
    echo "same output: $n commands, base $rev and the working tree"
fi
exit $status
