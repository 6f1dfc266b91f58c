#!/usr/bin/env bash
# Checks a bare-metal image: no heap, no operator new, no exception machinery; prints flash and RAM.
set -euo pipefail
elf=${1:?firmware.elf}
forbidden='malloc|calloc|realloc|free|_sbrk|_Znw|_Zna|_Zdl|_Zda|__cxa_allocate_exception|__cxa_throw|__cxa_begin_catch|_Unwind_|__gxx_personality'
if arm-none-eabi-nm "$elf" | grep -Ew "$forbidden" ; then
  echo "check_firmware: the image references heap or exception symbols (above)" >&2
  exit 1
fi
read -r text data bss _ < <(arm-none-eabi-size "$elf" | tail -1)
arena_hex=$(arm-none-eabi-nm -S "$elf" | awk '$4 == "g_arena" {print $2}')
arena=$([ -n "$arena_hex" ] && printf '%d' "0x$arena_hex" || echo "?")
echo "check_firmware: no malloc/free/new/exception symbols; flash (text+data) $((text + data)) B, RAM (data+bss) $((data + bss)) B of which the seamstream arena ${arena:-?} B"
