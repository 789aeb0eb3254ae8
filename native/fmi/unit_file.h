/* The unit file an FMU carries (resources/unit.bin): everything a unit needs, as named
 * arrays, written by src/hemo_fmu/fmu/unit_file.py.
 *
 * Layout (little-endian, every field 8-byte aligned):
 *     magic "HEMOUNIT" | u32 format version | u32 number of sections
 *     per section: name (32 bytes, NUL-padded) | u32 type (UF_F64, UF_I64, UF_TEXT) |
 *                  u32 0 | u64 count | count items (8 bytes each; text: count bytes,
 *                  NUL-padded to 8)
 *     u64 sum of the 64-bit words before it | u64 sum of (k + 1) x word k (mod 2^64)
 * The checksum catches a truncated or damaged file; the FMU's GUID, a section too, ties the
 * file to its model description. */
#ifndef HEMO_UNIT_FILE_H
#define HEMO_UNIT_FILE_H

#include <stddef.h>
#include <stdint.h>

#define UNIT_FILE_VERSION 1
#define UNIT_FILE_MAX_BYTES ((int64_t)1 << 30) /* a tree of 1e6 cells stays far below */

enum { UF_F64 = 1, UF_I64 = 2, UF_TEXT = 3 };

typedef struct uf_section {
    char name[33];
    int type;
    int64_t count;
    const void *data;
} uf_section;

typedef struct unit_file {
    unsigned char *bytes; /* the whole file, 8-byte aligned (malloc) */
    int64_t n_sections;
    uf_section *sections;
} unit_file;

/* Read and check path; 0 on success, else -1 with a one-line reason in msg. */
int uf_read(unit_file *uf, const char *path, char *msg, size_t len);
void uf_free(unit_file *uf);

/* A section of the given name and type with at least min_count items, or NULL (the
 * reason in msg: missing, wrong type, too short). */
const uf_section *uf_get(const unit_file *uf, const char *name, int type, int64_t min_count,
                         char *msg, size_t len);

#endif
