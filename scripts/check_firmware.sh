#!/usr/bin/env bash
# Checks a bare-metal image: no heap, no operator new, no exception machinery; prints flash and RAM.
#   scripts/check_firmware.sh IMAGE.elf
#   scripts/check_firmware.sh --self-test   objects that use new, delete, exceptions, malloc must fail
set -euo pipefail
# Symbol names, matched on the whole name (malloc, free, ...) or as a prefix for mangled and
# runtime families: operator new/delete in every overload (_Znwj, _ZnajSt..., _ZdlPvj, ...), the
# exception runtime (__cxa_*, _Unwind_*, __gxx_personality_v0).
forbidden_exact='malloc|calloc|realloc|free|_sbrk|_sbrk_r|_malloc_r|_free_r|memalign|posix_memalign'
forbidden_prefix='_Znw|_Zna|_Zdl|_Zda|__cxa_|_Unwind_|__gxx_personality'
offenders() {  # FILE: forbidden symbols it defines or references
  arm-none-eabi-nm "$1" | awk '{print $NF}' | grep -E "^(${forbidden_exact})\$|^(${forbidden_prefix})" | sort -u || true
}
if [ "${1:-}" = "--self-test" ]; then
  tmp=$(mktemp -d)
  trap 'rm -rf "$tmp"' EXIT
  flags="-mcpu=cortex-m7 -mthumb -mfloat-abi=hard -mfpu=fpv5-d16 -Os -c"
  printf 'int* f(){return new int(3);} void g(int* p){delete p;}\n' >"$tmp/new.cpp"
  printf 'void h(int x){if(x) throw x;}\n' >"$tmp/throw.cpp"
  printf '#include <stdlib.h>\nvoid* m(unsigned n){return malloc(n);}\n' >"$tmp/malloc.c"
  arm-none-eabi-g++ $flags "$tmp/new.cpp" -o "$tmp/new.o"
  arm-none-eabi-g++ $flags "$tmp/throw.cpp" -o "$tmp/throw.o"
  arm-none-eabi-gcc $flags "$tmp/malloc.c" -o "$tmp/malloc.o"
  for o in new throw malloc; do
    found=$(offenders "$tmp/$o.o" | tr '\n' ' ')
    if [ -z "$found" ]; then
      echo "check_firmware --self-test: $o.o was not caught" >&2
      exit 1
    fi
    echo "check_firmware --self-test: $o.o caught: $found"
  done
  exit 0
fi
elf=${1:?firmware.elf}
found=$(offenders "$elf")
if [ -n "$found" ]; then
  echo "$found"
  echo "check_firmware: the image references heap or exception symbols (above)" >&2
  exit 1
fi
read -r text data bss _ < <(arm-none-eabi-size "$elf" | tail -1)
arena_hex=$(arm-none-eabi-nm -S "$elf" | awk '$4 == "g_arena" {print $2}')
arena=$([ -n "$arena_hex" ] && printf '%d' "0x$arena_hex" || echo "?")
echo "check_firmware: no malloc/free/new/exception symbols; flash (text+data) $((text + data)) B, RAM (data+bss) $((data + bss)) B of which the seamstream arena ${arena:-?} B"
