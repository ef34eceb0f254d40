/* scene/ internals shared by the loaders. */
#ifndef RD_SCENE_INT_H
#define RD_SCENE_INT_H

#include "scene.h"

/* Reads and parses a JSON scene file (scene_json.c). */
enum rd_status rd_scene_load_json_file(const char *path, struct rd_scene **out,
				       struct rd_error *err);

/* Builds builtin:NAME (builtin.c); RD_ERR_INPUT for an unknown name. */
enum rd_status rd_scene__builtin(const char *name, struct rd_scene **out,
				 struct rd_error *err);

#endif
