// Which system interfaces the library may use. With POSIX (Linux, macOS, the BSDs) inputs are opened
// without blocking and checked with fstat, and large tables may ask for huge pages (<sys/mman.h>);
// elsewhere, or with DPA_NO_POSIX defined, the same functions use the standard library alone.
#pragma once

#if !defined(DPA_NO_POSIX) && __has_include(<unistd.h>) && __has_include(<fcntl.h>) && __has_include(<sys/stat.h>)
#define DPA_POSIX_FILES 1
#else
#define DPA_POSIX_FILES 0
#endif

#if DPA_POSIX_FILES && __has_include(<sys/mman.h>)
#define DPA_MEMORY_ADVICE 1
#else
#define DPA_MEMORY_ADVICE 0
#endif
