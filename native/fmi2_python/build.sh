#!/usr/bin/env sh
# Builds the FMU binary for linux64 from this folder's source, reproducibly: the same
# compiler on the same source gives the same bytes (no debug info, no build paths, no
# compiler ident, content-hash build id).  Usage: build.sh [OUTPUT.so]
# Default output: the copy shipped in the package (src/hemo_fmu/fmu/binaries/linux64/).
set -eu
here=$(cd "$(dirname "$0")" && pwd)
out=${1:-$here/../../src/hemo_fmu/fmu/binaries/linux64/hemo_fmi2_python.so}
mkdir -p "$(dirname "$out")"
out=$(cd "$(dirname "$out")" && pwd)/$(basename "$out")
cd "$here"
# -z defs: every symbol resolved at link time except through dlsym, i.e. the library
# does not depend on libpython (it loads it itself, see python_runtime.c)
${CC:-gcc} -std=gnu11 -O2 -fPIC -shared -fvisibility=hidden -fno-ident \
    -Wall -Wextra -Werror -Wno-format-truncation -ffile-prefix-map="$here"=. \
    -Wl,--build-id=sha1 -Wl,-z,defs -Wl,-z,now \
    -o "$out.tmp.$$" fmi2_python.c python_runtime.c resource_uri.c -ldl -lpthread
mv -f "$out.tmp.$$" "$out"  # atomic: a process reading the library never sees half of it
echo "$out"
