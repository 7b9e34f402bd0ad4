"""Import bpy, or say which Debian packages provide the system libraries it is missing."""

import re
import sys

# The shared libraries the bpy wheel links against, and the Debian packages holding them.
DEBIAN = {
    "libGL": "libgl1",
    "libEGL": "libegl1",
    "libX11": "libx11-6",
    "libXi": "libxi6",
    "libXrender": "libxrender1",
    "libXfixes": "libxfixes3",
    "libXxf86vm": "libxxf86vm1",
    "libSM": "libsm6",
    "libICE": "libice6",
    "libxkbcommon": "libxkbcommon0",
    "libvulkan": "libvulkan1",
}

try:
    import bpy  # noqa: F401
except ImportError as err:
    m = re.search(r"(lib[\w+-]+)\.so", str(err))
    lib = m.group(1) if m else None
    need = DEBIAN.get(lib, " ".join(sorted(set(DEBIAN.values()))))
    print(
        f"import bpy failed ({err}).\nInstall the system libraries: apt-get install -y {need}",
        file=sys.stderr,
    )
    sys.exit(1)
