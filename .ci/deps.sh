# Sourced by .ci/app and .ci/test: the Debian packages the window loads at run time, and a
# function that installs the ones this machine lacks.

# winit (X11 and Wayland), the Vulkan loader with Mesa's drivers (software Vulkan when there is
# no GPU), Mesa's GL and EGL (the fallback when there is no Vulkan), fonts and D-Bus (file dialogs).
window_packages=(libx11-6 libxcursor1 libxrandr2 libxi6 libx11-xcb1 libxkbcommon0 libxkbcommon-x11-0
    libwayland-client0 libvulkan1 mesa-vulkan-drivers libegl1 libegl-mesa0 libgl1 libgl1-mesa-dri
    libfontconfig1 libdbus-1-3)

# Installs those of the named packages that are missing, as root with apt; as another user,
# says which are missing and fails.
ensure_packages() {
    local missing=() p
    for p in "$@"; do
        dpkg -s "$p" >/dev/null 2>&1 || missing+=("$p")
    done
    ((${#missing[@]})) || return 0
    if [[ $(id -u) -ne 0 ]]; then
        echo "this needs: sudo apt-get install ${missing[*]}" >&2
        return 1
    fi
    echo "installing ${missing[*]}" >&2
    apt-get update -qq
    DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends "${missing[@]}"
}
