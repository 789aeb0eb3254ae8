/* The FMU's resource location (an RFC 3986 file URI, FMI 2.0 section 2.1.5) as a path. */
#include "resource_uri.h"

#include <stdio.h>
#include <string.h>
#include <dirent.h>

static int hex_value(char c)
{
    if (c >= '0' && c <= '9')
        return c - '0';
    if (c >= 'a' && c <= 'f')
        return c - 'a' + 10;
    if (c >= 'A' && c <= 'F')
        return c - 'A' + 10;
    return -1;
}

/* Every %XX becomes its byte (UTF-8 sequences such as %C3%BC for u-umlaut come out as the
 * file system's bytes); a '%' not followed by two hex digits is kept as it is. */
static void percent_decode(const char *in, char *out, size_t size)
{
    size_t n = 0;
    while (*in && n + 1 < size) {
        int hi = in[0] == '%' ? hex_value(in[1]) : -1;
        int lo = hi >= 0 ? hex_value(in[2]) : -1;
        if (lo >= 0) {
            out[n++] = (char)(hi * 16 + lo);
            in += 3;
        } else {
            out[n++] = *in++;
        }
    }
    out[n] = '\0';
}

/* The path part of file:///p, file://localhost/p, file:/p, or a plain path; NULL for a
 * remote host (file://server/p) or another scheme. */
static const char *path_part(const char *uri)
{
#ifdef _WIN32
    /* file:///C:/dir -> C:/dir; a plain C:\dir or C:/dir as it is */
    const char *p = uri;
    if (strncmp(p, "file://localhost/", 17) == 0) p += 16;
    else if (strncmp(p, "file:///", 8) == 0) p += 7;
    else if (strncmp(p, "file:/", 6) == 0) p += 5;
    if (p[0] == '/' && ((p[1] >= 'A' && p[1] <= 'Z') || (p[1] >= 'a' && p[1] <= 'z')) && p[2] == ':')
        return p + 1;
    if (((p[0] >= 'A' && p[0] <= 'Z') || (p[0] >= 'a' && p[0] <= 'z')) && p[1] == ':')
        return p;
#endif
    if (strncmp(uri, "file://localhost/", 17) == 0)
        return uri + 16;
    if (strncmp(uri, "file:///", 8) == 0)
        return uri + 7;
    if (strncmp(uri, "file://", 7) == 0)
        return NULL;
    if (strncmp(uri, "file:", 5) == 0)
        return uri[5] == '/' ? uri + 5 : NULL;
    return uri[0] == '/' ? uri : NULL;
}

static int is_directory(const char *path)
{
    DIR *dir = path[0] ? opendir(path) : NULL;
    if (dir)
        closedir(dir);
    return dir != NULL;
}

static void strip_trailing_slashes(char *path)
{
    size_t n = strlen(path);
    while (n > 1 && path[n - 1] == '/')
        path[--n] = '\0';
}

int resource_path(const char *uri, char *out, size_t size, char *why, size_t why_size)
{
    const char *raw = uri ? path_part(uri) : NULL;
    if (!raw) {
        snprintf(why, why_size, "fmuResourceLocation '%s' is not a local file URI. "
                 "Fix: pass file:///<extracted FMU>/resources", uri ? uri : "(null)");
        return 0;
    }
    percent_decode(raw, out, size);
    strip_trailing_slashes(out);
    if (is_directory(out))
        return 1;
    /* some hosts pass the path without encoding it: a literal '%' in a folder name */
    if (strlen(raw) < size) {
        snprintf(out, size, "%s", raw);
        strip_trailing_slashes(out);
        if (is_directory(out))
            return 1;
    }
    percent_decode(raw, out, size);
    snprintf(why, why_size, "the resources folder '%s' (from fmuResourceLocation '%s') does not exist. "
             "Fix: pass the URI of the extracted FMU's resources folder", out, uri);
    return 0;
}
