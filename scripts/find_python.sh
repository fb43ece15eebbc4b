#!/usr/bin/env sh
# Print the path of a Python interpreter of version $1 (e.g. 3.13): pythonX.Y on PATH, else pyenv.
# Exits 1 with instructions when none is found.
want="$1"
for candidate in "python$want" "$(command -v pyenv >/dev/null 2>&1 && pyenv root)/versions/$want"*/bin/python; do
  if command -v "$candidate" >/dev/null 2>&1 || [ -x "$candidate" ]; then
    if "$candidate" -c "import sys; sys.exit(0 if '%d.%d' % sys.version_info[:2] == '$want' else 1)" 2>/dev/null; then
      command -v "$candidate" 2>/dev/null || echo "$candidate"
      exit 0
    fi
  fi
done
echo "error: Python $want not found (needed for the bpy wheel). Install it, e.g. 'pyenv install $want'," \
     "or your OS package python$want, then run make again." >&2
exit 1
