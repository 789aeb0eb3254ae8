#ifndef FMI2_PYTHON_RESOURCE_URI_H
#define FMI2_PYTHON_RESOURCE_URI_H

#include <stddef.h>

/* Writes the local path of the resource-location URI to out[size] (fully percent-decoded,
 * file:///, file://localhost/, file:/ and plain absolute paths accepted) and returns 1
 * when that folder exists; otherwise returns 0 with the reason and fix in why. */
int resource_path(const char *uri, char *out, size_t size, char *why, size_t why_size);

#endif
