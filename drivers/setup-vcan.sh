#!/usr/bin/env bash
# Create the SocketCAN virtual interface vcan0 for `pendhil hil --profile vcan0` and the
# socketcan variant of the tests. Needs root and a kernel with the vcan module (most
# desktop/server kernels; not containers without CAP_NET_ADMIN or kernels built without
# CONFIG_CAN_VCAN).
#
#   sudo drivers/setup-vcan.sh          # create and bring up vcan0
#   sudo drivers/setup-vcan.sh --down   # remove it again
set -euo pipefail
IFACE="${IFACE:-vcan0}"

if ! command -v ip >/dev/null 2>&1; then
    echo "error: needs the ip command (iproute2)" >&2
    exit 1
fi

if [[ "${1:-}" == "--down" ]]; then
    if ! ip link show "$IFACE" >/dev/null 2>&1; then
        echo "no $IFACE: nothing to remove"
        exit 0
    fi
    ip link delete "$IFACE"
    echo "removed $IFACE"
    exit 0
fi

# the module is loaded (or built in) when /sys/module/vcan exists; no lsmod needed
if ! modprobe vcan 2>/dev/null && [[ ! -d /sys/module/vcan ]]; then
    echo "error: cannot load the vcan kernel module (kernel without CONFIG_CAN_VCAN, or" \
         "no permission: run as root)" >&2
    exit 1
fi
if ! ip link show "$IFACE" >/dev/null 2>&1; then
    ip link add dev "$IFACE" type vcan
fi
# a larger transmit queue: the loop sends 1 frame/ms, the rig 2.1 frames/ms
ip link set "$IFACE" txqueuelen 1000
ip link set up "$IFACE"
ip -details link show "$IFACE"
echo "$IFACE is up; try: candump $IFACE  (can-utils) or pendhil hil --profile vcan0"
