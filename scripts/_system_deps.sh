# Sourced by scripts/test: Debian packages the tests use (urdfdom's check_urdf,
# chromium for the browser tests). Installed when missing and apt-get is
# usable; otherwise the tests that need them skip and say why.
need=()
command -v check_urdf >/dev/null 2>&1 || need+=(liburdfdom-tools)
command -v chromium >/dev/null 2>&1 || need+=(chromium)
if [ "${#need[@]}" -gt 0 ]; then
  if command -v apt-get >/dev/null 2>&1 && [ "$(id -u)" = "0" ]; then
    echo "scripts: installing Debian packages: ${need[*]}" >&2
    (apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends "${need[@]}") >&2 \
      || echo "scripts: could not install ${need[*]}; the tests that need them will skip" >&2
  else
    echo "scripts: ${need[*]} missing and apt-get unavailable (not root); the tests that need them will skip" >&2
  fi
fi
