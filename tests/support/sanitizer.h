// ATENA_SANITIZER_ALLOCATOR is defined in a build with ASan or TSan, whose allocator replaces
// glibc's malloc: tests of glibc's allocator behaviour (mallopt, mallinfo2, what stays resident)
// skip there and say why.
#pragma once

#if defined(__SANITIZE_ADDRESS__) || defined(__SANITIZE_THREAD__)
#define ATENA_SANITIZER_ALLOCATOR 1
#elif defined(__has_feature)
#if __has_feature(address_sanitizer) || __has_feature(thread_sanitizer)
#define ATENA_SANITIZER_ALLOCATOR 1
#endif
#endif
