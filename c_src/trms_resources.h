/* Start values from the FMU's resources/ folder: how an augmented FMU carries its fitted
 * parameters with the same binaries as the base FMU (no compiler at augmentation time).
 *
 * resources/start_values.txt, ASCII, one item per line, written by trms.runtime.augment:
 *     trms-start-values 1
 *     guid {GUID of the augmented modelDescription.xml}
 *     base {GUID of the binary it applies to, trms_guid}
 *     <parameter name> <value>          (Real: a finite %.17g number; Integer; Boolean true/false)
 *     ...
 *     checksum <16 hex digits>          (FNV-1a 64 of every byte before this line)
 * The file is untrusted input: every line is checked (a declared parameter, named once, a value
 * within its min and max of modelDescription.xml) and the values are applied all or nothing. */
#ifndef TRMS_RESOURCES_H
#define TRMS_RESOURCES_H

#include "trms_vars.h"

#define TRMS_START_VALUES_FILE "start_values.txt"

typedef enum trms_resource_status {
    TRMS_RESOURCES_NONE = 0,    /* no resource folder given, or no start_values.txt in it */
    TRMS_RESOURCES_APPLIED = 1, /* every value checked and written into *p */
    TRMS_RESOURCES_BAD = 2      /* refused; msg says why and *p is unchanged */
} trms_resource_status;

/* Reads start_values.txt from the folder of the file URI `location` (fmi2Instantiate's
 * fmuResourceLocation) and, when it exists, checks it against fmu_guid (the GUID the importer
 * read from modelDescription.xml) and binary_guid (the one compiled in), then overwrites the
 * parameters it names in *p. */
trms_resource_status trms_read_start_values(const char *location, const char *fmu_guid, const char *binary_guid,
                                            trms_params *p, char *msg, size_t len);

#endif
