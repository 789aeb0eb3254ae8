/* Reading the unit file (unit_file.h).  Every length is checked against the bytes read
 * before it is used: the file may be damaged, or not ours. */
#include "unit_file.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* (sum of the 64-bit words, sum of (k + 1) x word k), mod 2^64 (unit_file.py's checksum) */
static void checksum(const unsigned char *p, int64_t n_words, uint64_t *a, uint64_t *b)
{
    uint64_t sa = 0, sb = 0;
    for (int64_t k = 0; k < n_words; k++) {
        uint64_t w = 0;
        for (int j = 7; j >= 0; j--) w = (w << 8) | p[8 * k + j];
        sa += w;
        sb += (uint64_t)(k + 1) * w;
    }
    *a = sa;
    *b = sb;
}

static uint64_t read_u64(const unsigned char *p)
{
    uint64_t v = 0;
    for (int k = 7; k >= 0; k--) v = (v << 8) | p[k];
    return v;
}

static uint32_t read_u32(const unsigned char *p)
{
    return (uint32_t)p[0] | (uint32_t)p[1] << 8 | (uint32_t)p[2] << 16 | (uint32_t)p[3] << 24;
}

static int host_is_little_endian(void)
{
    const uint16_t one = 1;
    return *(const unsigned char *)&one == 1;
}

void uf_free(unit_file *uf)
{
    free(uf->bytes);
    free(uf->sections);
    memset(uf, 0, sizeof *uf);
}

static int fail(unit_file *uf, char *msg, size_t len, const char *path, const char *why)
{
    snprintf(msg, len, "%s: %s. Fix: rebuild the FMU with hemo-fmu build", path, why);
    uf_free(uf);
    return -1;
}

int uf_read(unit_file *uf, const char *path, char *msg, size_t len)
{
    memset(uf, 0, sizeof *uf);
    if (!host_is_little_endian())
        return fail(uf, msg, len, path, "this FMU's binary needs a little-endian processor");
    FILE *f = fopen(path, "rb");
    if (!f) return fail(uf, msg, len, path, "cannot be opened (is the FMU unpacked whole?)");
    int64_t size = -1;
    if (fseek(f, 0, SEEK_END) == 0) size = (int64_t)ftell(f);
    if (size < 32 || size > UNIT_FILE_MAX_BYTES || size % 8 != 0 || fseek(f, 0, SEEK_SET) != 0) {
        fclose(f);
        return fail(uf, msg, len, path, "is not a unit file hemo-fmu wrote (its size)");
    }
    uf->bytes = malloc((size_t)size);
    if (!uf->bytes) {
        fclose(f);
        return fail(uf, msg, len, path, "out of memory reading it");
    }
    size_t got = fread(uf->bytes, 1, (size_t)size, f);
    fclose(f);
    if ((int64_t)got != size) return fail(uf, msg, len, path, "could not be read whole");
    const unsigned char *b = uf->bytes;
    if (memcmp(b, "HEMOUNIT", 8) != 0) return fail(uf, msg, len, path, "is not a unit file (magic)");
    if (read_u32(b + 8) != UNIT_FILE_VERSION)
        return fail(uf, msg, len, path, "has another format version than this binary reads");
    uint64_t sum_a, sum_b;
    checksum(b, (size - 16) / 8, &sum_a, &sum_b);
    if (read_u64(b + size - 16) != sum_a || read_u64(b + size - 8) != sum_b)
        return fail(uf, msg, len, path, "is damaged or truncated (its checksum does not match)");
    int64_t n = read_u32(b + 12);
    uf->sections = calloc((size_t)(n > 0 ? n : 1), sizeof *uf->sections);
    if (!uf->sections) return fail(uf, msg, len, path, "out of memory reading it");
    int64_t at = 16, end = size - 16;
    for (int64_t k = 0; k < n; k++) {
        if (end - at < 48) return fail(uf, msg, len, path, "ends inside a section header");
        uf_section *s = &uf->sections[k];
        memcpy(s->name, b + at, 32);
        s->name[32] = '\0';
        s->type = (int)read_u32(b + at + 32);
        uint64_t count = read_u64(b + at + 40);
        at += 48;
        if (s->type != UF_F64 && s->type != UF_I64 && s->type != UF_TEXT)
            return fail(uf, msg, len, path, "has a section of unknown type");
        uint64_t room = (uint64_t)(end - at);
        uint64_t bytes = s->type == UF_TEXT ? (count + 7) / 8 * 8 : count * 8;
        if (count > room || bytes > room) return fail(uf, msg, len, path, "ends inside a section");
        s->count = (int64_t)count;
        s->data = b + at;
        at += (int64_t)bytes;
    }
    if (at != end) return fail(uf, msg, len, path, "has bytes after its last section");
    uf->n_sections = n;
    return 0;
}

const uf_section *uf_get(const unit_file *uf, const char *name, int type, int64_t min_count,
                         char *msg, size_t len)
{
    for (int64_t k = 0; k < uf->n_sections; k++) {
        const uf_section *s = &uf->sections[k];
        if (strcmp(s->name, name) != 0) continue;
        if (s->type != type || s->count < min_count) {
            snprintf(msg, len, "unit file: section '%s' has the wrong type or too few items "
                               "(%lld). Fix: rebuild the FMU with hemo-fmu build",
                     name, (long long)s->count);
            return NULL;
        }
        return s;
    }
    snprintf(msg, len, "unit file: no section '%s'. Fix: rebuild the FMU with hemo-fmu build",
             name);
    return NULL;
}
