#!/bin/sh
# Stub every target Cargo.toml names (src/main.rs, src/lib.rs, each [[bench]] and [[test]]), so that the
# Dockerfile's dependency stage can build the dependencies before the sources are copied. Run in the directory that
# holds Cargo.toml; it never overwrites an existing file. The target names are read from the manifest, so a new
# bench or test cannot be forgotten here.
set -eu
mkdir -p src benches tests
[ -e src/main.rs ] || echo 'fn main() {}' > src/main.rs
[ -e src/lib.rs ] || : > src/lib.rs
kind=""
while IFS= read -r line; do
  case "$line" in
    '[[bench]]') kind=benches ;;
    '[[test]]') kind=tests ;;
    '['*) kind="" ;;
    name\ =*)
      if [ -n "$kind" ]; then
        name=$(printf '%s\n' "$line" | sed 's/^name = "\(.*\)"$/\1/')
        [ -e "$kind/$name.rs" ] || echo 'fn main() {}' > "$kind/$name.rs"
        kind=""
      fi ;;
  esac
done < Cargo.toml
