/* Internal: the range checks of the region options' table (sr_options.c). */
#ifndef SR_OPTIONS_H
#define SR_OPTIONS_H

#include "stepreach.h"

/* Check every field of o against its row of the option table, in the table's order: SR_OK,
 * or SR_EINVAL with a message naming the first field outside its range written into msg
 * (SR_MSG bytes). */
int sr_region_opts_check_ranges(const sr_region_opts *o, char *msg);

#endif
