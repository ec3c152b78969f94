/**
 * @file config.h
 * @brief Build the RigConfig from rig_config.h and generated_params.h.
 *        The only logic file that sees the build-time headers.
 */
#ifndef RWP_CONFIG_H
#define RWP_CONFIG_H

#include "rig.h"

/** Fill `c` with this build's constants. */
void rig_default_config(RigConfig *c);

#endif
