/* Work memory of CasADi's generated functions (shared by step.c, advance.c and driver.c).
 * An MX function uses entries of its argument and result pointer arrays past its own inputs
 * for the calls it makes, so both arrays get the sizes the functions ask for. */
#ifndef TAREK_WORKSPACE_H
#define TAREK_WORKSPACE_H

#include <stdlib.h>

#include "generated.h"

typedef int (*tarek_work_fn)(casadi_int *, casadi_int *, casadi_int *, casadi_int *);

typedef struct {
  const double **arg;
  double **res;
  casadi_int *iw;
  double *w;
} tarek_workspace;

static void tarek_release(tarek_workspace *ws) {
  free(ws->arg); free(ws->res); free(ws->iw); free(ws->w);
  ws->arg = 0; ws->res = 0; ws->iw = 0; ws->w = 0;
}

/* Room for every function in fns (count of them). Returns 0 on success. */
static int tarek_allocate(tarek_workspace *ws, const tarek_work_fn *fns, int count) {
  casadi_int arg = 8, res = 8, iw = 0, w = 0;
  for (int f = 0; f < count; ++f) {
    casadi_int a, r, i, d;
    if (fns[f](&a, &r, &i, &d)) return 1;
    if (a > arg) arg = a;
    if (r > res) res = r;
    if (i > iw) iw = i;
    if (d > w) w = d;
  }
  ws->arg = malloc(sizeof(double *) * arg);
  ws->res = malloc(sizeof(double *) * res);
  ws->iw = malloc(sizeof(casadi_int) * (iw + 1));
  ws->w = malloc(sizeof(double) * (w + 1));
  if (!ws->arg || !ws->res || !ws->iw || !ws->w) { tarek_release(ws); return 1; }
  return 0;
}

#ifndef TAREK_EXPORT /* an FMU build defines it empty: only its FMI functions are exported */
#define TAREK_EXPORT __attribute__((visibility("default")))
#endif

#endif
