#include "trms_resources.h"

#include <errno.h>
#include <limits.h>
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "trms_core.h"

/* A start-value file is a few kilobytes; anything larger is not one of ours. */
enum { MAX_FILE = 1 << 20, MAX_PATH = 4096 };

static trms_resource_status bad(char *msg, size_t len, const char *fmt, const char *what)
{
    if (msg && len) {
        snprintf(msg, len, fmt, what);
    }
    return TRMS_RESOURCES_BAD;
}

static int hex_value(char c)
{
    return c >= '0' && c <= '9' ? c - '0' : c >= 'a' && c <= 'f' ? c - 'a' + 10 : c >= 'A' && c <= 'F' ? c - 'A' + 10 : -1;
}

/* The local path of a file URI (RFC 8089: file:///p, file://localhost/p, file:/p), percent
 * escapes decoded, with the file name appended; 0 when the location is not such a URI. */
static int uri_to_path(const char *uri, char *path, size_t len)
{
    const char *s = NULL;
    if (strncmp(uri, "file:///", 8) == 0) {
        s = uri + 7;
    } else if (strncmp(uri, "file://localhost/", 17) == 0) {
        s = uri + 16;
    } else if (strncmp(uri, "file:/", 6) == 0 && uri[6] != '/') {
        s = uri + 5;
    } else {
        return 0;
    }
#ifdef _WIN32
    if (s[0] == '/' && s[1] && s[2] == ':') {
        ++s; /* file:///C:/dir is C:/dir */
    }
#endif
    size_t j = 0;
    for (; *s; ++s) {
        char c = *s;
        if (c == '%') {
            const int hi = hex_value(s[1]), lo = hi < 0 ? -1 : hex_value(s[2]);
            if (lo < 0 || (hi == 0 && lo == 0)) {
                return 0;
            }
            c = (char)(16 * hi + lo);
            s += 2;
        }
        if (j + 1 >= len) {
            return 0;
        }
        path[j++] = c;
    }
    while (j > 0 && path[j - 1] == '/') {
        --j;
    }
    const int n = snprintf(path + j, len - j, "/%s", TRMS_START_VALUES_FILE);
    return n > 0 && (size_t)n < len - j;
}

static uint64_t fnv1a(const char *b, size_t n)
{
    uint64_t h = 1469598103934665603ull;
    for (size_t k = 0; k < n; ++k) {
        h = (h ^ (unsigned char)b[k]) * 1099511628211ull;
    }
    return h;
}

/* The whole file as a NUL-terminated string (malloc'd); NULL when it cannot be read. */
static char *read_file(FILE *f, size_t *size)
{
    char *text = malloc(MAX_FILE + 1);
    if (!text) {
        return NULL;
    }
    *size = fread(text, 1, MAX_FILE + 1, f);
    if (ferror(f) || *size > MAX_FILE || memchr(text, '\0', *size)) {
        free(text);
        return NULL;
    }
    text[*size] = '\0';
    return text;
}

static const trms_var_info *parameter_named(const char *name)
{
    for (int k = 0; k < TRMS_N_VARS; ++k) {
        if (trms_vars[k].causality == TRMS_PARAMETER && strcmp(trms_vars[k].name, name) == 0) {
            return &trms_vars[k];
        }
    }
    return NULL;
}

/* One "name value" line into *p, checked as fmi2SetReal/Integer/Boolean would check it. */
static trms_resource_status apply_line(char *line, trms_params *p, unsigned char *seen, char *msg, size_t len)
{
    char *space = strchr(line, ' ');
    if (!space) {
        return bad(msg, len, "line \"%.60s\" is not \"name value\"", line);
    }
    *space = '\0';
    const char *text = space + 1;
    const trms_var_info *v = parameter_named(line);
    if (!v) {
        return bad(msg, len, "\"%.60s\" is not a parameter of this FMU", line);
    }
    const size_t at = (size_t)(v - trms_vars);
    if (seen[at]) {
        return bad(msg, len, "parameter %s is given twice", v->name);
    }
    seen[at] = 1;
    char *end = NULL;
    char *addr = (char *)p + v->index;
    if (v->kind == TRMS_BOOLEAN) {
        const int b = strcmp(text, "true") == 0 ? 1 : strcmp(text, "false") == 0 ? 0 : -1;
        if (b < 0) {
            return bad(msg, len, "value of Boolean %s is not true or false", v->name);
        }
        memcpy(addr, &b, sizeof b);
        return TRMS_RESOURCES_APPLIED;
    }
    errno = 0;
    const double d = v->kind == TRMS_REAL ? strtod(text, &end) : (double)strtol(text, &end, 10);
    if (end == text || *end != '\0' || errno == ERANGE ||
        (v->kind == TRMS_INTEGER && (d < INT_MIN || d > INT_MAX))) {
        return bad(msg, len, "value of %s is not a number of its type", v->name);
    }
    char why[256];
    if (trms_check_bound(v, d, why, sizeof why) != TRMS_OK) {
        return bad(msg, len, "%s", why);
    }
    if (v->kind == TRMS_REAL) {
        memcpy(addr, &d, sizeof d);
    } else {
        const int i = (int)d;
        memcpy(addr, &i, sizeof i);
    }
    return TRMS_RESOURCES_APPLIED;
}

/* "key value" header lines: the value after key and one space, or NULL. */
static const char *header_value(const char *line, const char *key)
{
    const size_t n = strlen(key);
    return strncmp(line, key, n) == 0 && line[n] == ' ' ? line + n + 1 : NULL;
}

static trms_resource_status parse(char *text, size_t size, const char *fmu_guid, const char *binary_guid,
                                  trms_params *p, char *msg, size_t len)
{
    /* the checksum line ends the file; every byte before it is covered */
    char *last = NULL;
    for (char *s = strstr(text, "\nchecksum "); s; s = strstr(s + 1, "\nchecksum ")) {
        last = s;
    }
    if (!last) {
        return bad(msg, len, "%s has no checksum line", TRMS_START_VALUES_FILE);
    }
    char expected[32];
    snprintf(expected, sizeof expected, "%016llx", (unsigned long long)fnv1a(text, (size_t)(last - text) + 1));
    const char *sum = last + 10;
    if (strncmp(sum, expected, 16) != 0 || (sum[16] != '\0' && strcmp(sum + 16, "\n") != 0) ||
        (size_t)(sum + 16 - text) + (sum[16] ? 1u : 0u) != size) {
        return bad(msg, len, "%s fails its checksum: it was changed after it was written", TRMS_START_VALUES_FILE);
    }
    last[1] = '\0';
    trms_params next = *p;
    unsigned char seen[TRMS_N_VARS] = {0};
    int k = 0;
    for (char *line = text, *eol; *line; line = eol + 1, ++k) {
        eol = strchr(line, '\n'); /* every line ends with one: last[1] = '\0' is after a newline */
        *eol = '\0';
        const char *value;
        if (k == 0) {
            if (strcmp(line, "trms-start-values 1") != 0) {
                return bad(msg, len, "%s is not a trms start-value file of format 1", TRMS_START_VALUES_FILE);
            }
        } else if (k == 1) {
            if (!(value = header_value(line, "guid")) || !fmu_guid || strcmp(value, fmu_guid) != 0) {
                return bad(msg, len, "the GUID in %s is not the one of modelDescription.xml", TRMS_START_VALUES_FILE);
            }
        } else if (k == 2) {
            if (!(value = header_value(line, "base")) || strcmp(value, binary_guid) != 0) {
                return bad(msg, len, "%s was written for another binary (its base GUID is not this binary's)",
                           TRMS_START_VALUES_FILE);
            }
        } else if (apply_line(line, &next, seen, msg, len) != TRMS_RESOURCES_APPLIED) {
            return TRMS_RESOURCES_BAD;
        }
    }
    if (k < 3) {
        return bad(msg, len, "%s lacks its guid and base lines", TRMS_START_VALUES_FILE);
    }
    *p = next;
    return TRMS_RESOURCES_APPLIED;
}

trms_resource_status trms_read_start_values(const char *location, const char *fmu_guid, const char *binary_guid,
                                            trms_params *p, char *msg, size_t len)
{
    char path[MAX_PATH];
    if (!location || !uri_to_path(location, path, sizeof path)) {
        return TRMS_RESOURCES_NONE;
    }
    FILE *f = fopen(path, "rb");
    if (!f) {
        return TRMS_RESOURCES_NONE;
    }
    size_t size = 0;
    char *text = read_file(f, &size);
    fclose(f);
    if (!text) {
        return bad(msg, len, "%s cannot be read (larger than 1 MiB, or not text)", TRMS_START_VALUES_FILE);
    }
    const trms_resource_status st = parse(text, size, fmu_guid, binary_guid, p, msg, len);
    free(text);
    return st;
}
