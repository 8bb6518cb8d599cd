#!/usr/bin/env python3
"""The runtime as a head unit builds it: configure, build and install the runtime alone, shared.

runtime_only_test.py SOURCE_DIR SCRATCH_DIR CMAKE [COMPILER_LAUNCHER]

1. Configures SOURCE_DIR with the bake, the tools and the tests off and BUILD_SHARED_LIBS=ON, with
   find_package of GDAL, OpenImageIO, TBB and CGAL disabled (CMAKE_DISABLE_FIND_PACKAGE_*): the
   configure must not ask for them, although they are installed on this machine. Builds it and
   installs it into SCRATCH_DIR/prefix.
2. Checks the install: exactly the public headers (runtime/include/clearroute) and the generated
   ones (version.h, one export header per library), no private header; every library a shared
   object with SONAME libclearroute_NAME.so.MAJOR.MINOR; clearrouteConfig.cmake and its version
   file; no library needs GDAL, OpenImageIO, TBB or CGAL (ldd, the whole closure; CGAL is
   header-only, so its GMP C++ binding, MPFR and Boost stand for it; plain GMP comes with Debian's
   libcurl through librtmp and GnuTLS); hidden visibility: no private (clearroute::detail) symbol
   exported but deform's (exported for the tests), no anonymous-namespace one anywhere.
3. Builds tests/package/consumer against the prefix (every component from C++, the C API from
   C11) and runs it.
Prints what it found; exits 1 with one line per problem."""
import glob
import os
import re
import shutil
import subprocess
import sys

FORBIDDEN = ["GDAL", "OpenImageIO", "TBB", "CGAL"]
FORBIDDEN_LIBS = re.compile(r"lib(gdal|OpenImageIO|tbb|gmpxx|mpfr|boost|CGAL)[^ ]*\.so")


def run(args, cwd=None, env=None):
    r = subprocess.run(args, cwd=cwd, env=env, capture_output=True, text=True)
    if r.returncode != 0:
        raise RuntimeError(f"{' '.join(args)} failed ({r.returncode}):\n{r.stdout[-4000:]}\n{r.stderr[-4000:]}")
    return r.stdout


def main() -> int:
    if len(sys.argv) not in (4, 5):
        print(__doc__, file=sys.stderr)
        return 2
    source, scratch, cmake = sys.argv[1], sys.argv[2], sys.argv[3]
    launcher = sys.argv[4] if len(sys.argv) == 5 else ""
    build, prefix = os.path.join(scratch, "build"), os.path.join(scratch, "prefix")
    shutil.rmtree(prefix, ignore_errors=True)
    os.makedirs(scratch, exist_ok=True)
    problems = []

    configure = [cmake, "-S", source, "-B", build, "-G", "Ninja", "-DCMAKE_BUILD_TYPE=Release",
                 "-DCLEARROUTE_BUILD_BAKE=OFF", "-DCLEARROUTE_BUILD_TOOLS=OFF", "-DCLEARROUTE_BUILD_TESTS=OFF",
                 "-DBUILD_SHARED_LIBS=ON", f"-DCMAKE_INSTALL_PREFIX={prefix}"]
    configure += [f"-DCMAKE_DISABLE_FIND_PACKAGE_{p}=ON" for p in FORBIDDEN]
    if launcher:
        configure += [f"-DCMAKE_CXX_COMPILER_LAUNCHER={launcher}", f"-DCMAKE_C_COMPILER_LAUNCHER={launcher}"]
    # A stale cache from an earlier run must not hide a find_package: configure afresh (the build
    # directory itself is kept, so unchanged objects need no rebuild).
    if os.path.exists(os.path.join(build, "CMakeCache.txt")):
        os.remove(os.path.join(build, "CMakeCache.txt"))
    run(configure)
    cache = open(os.path.join(build, "CMakeCache.txt")).read()
    for p in FORBIDDEN:
        if re.search(rf"^{p}_DIR:PATH=(?!{p}_DIR-NOTFOUND)", cache, re.M):
            problems.append(f"the runtime-only configure found {p}")
    run([cmake, "--build", build, "-j", "2"])
    run([cmake, "--install", build])

    # Headers: the public ones and the generated ones, nothing private.
    include = os.path.join(prefix, "include", "clearroute")
    installed = sorted(os.path.basename(p) for p in glob.glob(os.path.join(include, "*")))
    public = sorted(os.path.basename(p) for p in glob.glob(os.path.join(source, "runtime", "include", "clearroute", "*.h")))
    libs = sorted(re.sub(r"^libclearroute_(.*)\.so$", r"\1", os.path.basename(p))
                  for p in glob.glob(os.path.join(prefix, "lib", "libclearroute_*.so")))
    expected = sorted(public + ["version.h"] + [f"{name}_export.h" for name in libs])
    if installed != expected:
        problems.append(f"installed headers {sorted(set(installed) ^ set(expected))} differ from the public ones")
    for private in ("mba.h", "arrange_landmarks.h", "select_landmarks.h", "deform_frame.h", "cdt.h"):
        if private in installed:
            problems.append(f"private header {private} installed")
    want_libs = {"core", "format", "stream", "nav", "deform", "render", "panorama", "deform_shader", "gl", "c"}
    if set(libs) != want_libs:
        problems.append(f"libraries {libs}, expected {sorted(want_libs)}")
    cmake_dir = os.path.join(prefix, "lib", "cmake", "clearroute")
    for f in ("clearrouteConfig.cmake", "clearrouteConfigVersion.cmake", "clearrouteTargets.cmake"):
        if not os.path.exists(os.path.join(cmake_dir, f)):
            problems.append(f"no {f}")

    version = re.search(r"project\(clearroute VERSION (\d+)\.(\d+)\.(\d+)", open(os.path.join(source, "CMakeLists.txt")).read())
    major_minor, full = f"{version[1]}.{version[2]}", f"{version[1]}.{version[2]}.{version[3]}"
    closure = set()
    exported = {}
    for name in libs:
        so = os.path.join(prefix, "lib", f"libclearroute_{name}.so")
        dynamic = run(["readelf", "-d", so])
        soname = re.search(r"\(SONAME\)\s+Library soname: \[(.*)\]", dynamic)
        if not soname or soname[1] != f"libclearroute_{name}.so.{major_minor}":
            problems.append(f"{so}: SONAME {soname[1] if soname else None}, expected libclearroute_{name}.so.{major_minor}")
        if not os.path.exists(f"{so}.{full}"):
            problems.append(f"no {so}.{full}")
        for line in run(["ldd", so]).splitlines():
            closure.add(line.split()[0])
            if "not found" in line:
                problems.append(f"{so}: {line.strip()}")
        symbols = run(["nm", "-DC", "--defined-only", so]).splitlines()
        ours = [s for s in symbols if "clearroute::" in s]
        exported[name] = len(ours)
        detail = [s for s in ours if "clearroute::detail::" in s]
        if detail and name != "deform":
            problems.append(f"{so} exports private symbols, e.g. {detail[0]}")
        anonymous = [s for s in symbols if "(anonymous namespace)" in s]
        if anonymous:
            problems.append(f"{so} exports anonymous-namespace symbols, e.g. {anonymous[0]}")
    bad = sorted(lib for lib in closure if FORBIDDEN_LIBS.search(lib))
    if bad:
        problems.append(f"the runtime's libraries need {bad}")

    # A project of its own against the prefix.
    consumer = os.path.join(scratch, "consumer")
    shutil.rmtree(consumer, ignore_errors=True)
    run([cmake, "-S", os.path.join(source, "tests", "package", "consumer"), "-B", consumer, "-G", "Ninja",
         "-DCMAKE_BUILD_TYPE=Release", f"-DCMAKE_PREFIX_PATH={prefix}"] +
        ([f"-DCMAKE_CXX_COMPILER_LAUNCHER={launcher}", f"-DCMAKE_C_COMPILER_LAUNCHER={launcher}"] if launcher else []))
    run([cmake, "--build", consumer])
    print(run([os.path.join(consumer, "installed_check"), os.path.join(source, "runtime", "shaders", "deform.glsl"),
               full]).strip())
    print(run([os.path.join(consumer, "c_check")]).strip())

    print(f"runtime-only install: {len(libs)} shared libraries ({', '.join(libs)}), {len(installed)} headers; "
          f"symbols exported (clearroute::): {', '.join(f'{k} {v}' for k, v in exported.items())}")
    print("the libraries need: " + ", ".join(sorted(os.path.basename(l) for l in closure)))
    for p in problems:
        print(p, file=sys.stderr)
    return 1 if problems else 0


if __name__ == "__main__":
    try:
        sys.exit(main())
    except RuntimeError as e:
        print(e, file=sys.stderr)
        sys.exit(1)
