/* config.h - a small INI reader: "[section]" headers, "key = value" lines, '#' and ';' comments.
 *
 * The reader knows no keys: it hands every section header and every entry to a callback, which
 * decides what they mean (cli.c maps them onto the option setters). No global state.
 *
 * Syntax (docs/config.md): leading/trailing white space of lines, keys and values is ignored; a
 * line whose first non-blank character is '#' or ';' is a comment, and so is the rest of a line
 * from a '#' or ';' that follows white space; blank lines are skipped; a value may be empty.
 * Lines are at most CONFIG_MAX_LINE - 2 characters (newline excluded).
 *
 * Error rule: config_read() returns 0, -EINVAL (syntax, or the callback refused an entry), or the
 * negative errno of fopen/read; err then holds one line "PATH:LINE: problem" (or "cannot read
 * config file PATH: <strerror>"), without a newline.
 */
#ifndef IMULOG_CONFIG_H
#define IMULOG_CONFIG_H

#include <stddef.h>

#define CONFIG_MAX_LINE 1024

/* Called for a section header (key and value NULL) and for each entry (section is NULL before the
 * first header). Returns 0, or a negative errno with the problem in why (no FILE:LINE prefix: the
 * reader adds it). */
typedef int (*config_entry_fn)(void *ctx, const char *section, const char *key, const char *value,
			       unsigned int line, char *why, size_t n);

int config_read(const char *path, config_entry_fn fn, void *ctx, char *err, size_t n);

#endif
