/* An exported law (law.h) as an FMI 2.0 co-simulation FMU.  The FMI 2.0 C interface is
   declared here from the standard's text (FMI 2.0.x, section 2.1 and 4.2), so the FMU needs
   no header beyond C99's.

   Variables (their names and numbers in modelDescription.xml, written by export/fmu.py), for
   n = LAW_N joints, value reference = block * n + j (j = 0 .. n-1, named NAME[j+1]):
       block 0..4, inputs: y, q_d, qd_d, qdd_d, tau_prev (the plug-in protocol's step)
       block 5, output: tau
   Initialization sees y and tau_prev as y0 and tau0 (law_reset); each doStep(t, L) steps the
   law once on the inputs set, and tau holds its torque until the next step.  The step size
   must be the law's period LAW_PERIOD.  A step whose inputs or torque are not finite returns
   fmi2Error, the torque not updated. */
#include <math.h>
#include <stddef.h>
#include <string.h>

#include "law.h"
#include "law_guid.h" /* LAW_GUID, the FMU's: export/fmu.py writes it */

typedef void* fmi2Component;
typedef void* fmi2ComponentEnvironment;
typedef void* fmi2FMUstate;
typedef unsigned int fmi2ValueReference;
typedef double fmi2Real;
typedef int fmi2Integer;
typedef int fmi2Boolean;
typedef char fmi2Char;
typedef const fmi2Char* fmi2String;
typedef char fmi2Byte;

typedef enum { fmi2OK, fmi2Warning, fmi2Discard, fmi2Error, fmi2Fatal, fmi2Pending } fmi2Status;
typedef enum { fmi2ModelExchange, fmi2CoSimulation } fmi2Type;
typedef enum {
  fmi2DoStepStatus,
  fmi2PendingStatus,
  fmi2LastSuccessfulTime,
  fmi2Terminated
} fmi2StatusKind;

typedef void (*fmi2CallbackLogger)(fmi2ComponentEnvironment, fmi2String, fmi2Status, fmi2String,
                                   fmi2String, ...);
typedef void* (*fmi2CallbackAllocateMemory)(size_t, size_t);
typedef void (*fmi2CallbackFreeMemory)(void*);
typedef void (*fmi2StepFinished)(fmi2ComponentEnvironment, fmi2Status);
typedef struct {
  const fmi2CallbackLogger logger;
  const fmi2CallbackAllocateMemory allocateMemory;
  const fmi2CallbackFreeMemory freeMemory;
  const fmi2StepFinished stepFinished;
  const fmi2ComponentEnvironment componentEnvironment;
} fmi2CallbackFunctions;

#define N_INPUTS 5
#define N_VARIABLES ((N_INPUTS + 1) * LAW_N)

typedef struct {
  law_state law;
  fmi2Real value[N_VARIABLES]; /* inputs, then the torque */
  const fmi2CallbackFunctions* cb;
  char name[64];
  fmi2Real time;
} instance;

static void say(instance* c, fmi2Status status, const char* message) {
  if (c->cb && c->cb->logger)
    c->cb->logger(c->cb->componentEnvironment, c->name, status, "tdetsm", "%s", message);
}

const char* fmi2GetTypesPlatform(void) { return "default"; }
const char* fmi2GetVersion(void) { return "2.0"; }

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean on, size_t n, const fmi2String cat[]) {
  (void)c, (void)on, (void)n, (void)cat;
  return fmi2OK;
}

static void clear(instance* c) {
  int i;
  law_init(&c->law);
  for (i = 0; i < N_VARIABLES; ++i) c->value[i] = 0.0;
  c->time = 0.0;
}

fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String fmuGUID,
                              fmi2String resources, const fmi2CallbackFunctions* functions,
                              fmi2Boolean visible, fmi2Boolean loggingOn) {
  instance* c;
  (void)resources, (void)visible, (void)loggingOn;
  if (!functions || !functions->allocateMemory || fmuType != fmi2CoSimulation) return NULL;
  if (!fmuGUID || strcmp(fmuGUID, LAW_GUID) != 0) {
    if (functions->logger)
      functions->logger(functions->componentEnvironment, instanceName, fmi2Error, "tdetsm",
                        "the GUID %s is not this FMU's", fmuGUID ? fmuGUID : "(none)");
    return NULL;
  }
  c = (instance*)functions->allocateMemory(1, sizeof(instance));
  if (!c) return NULL;
  c->cb = functions;
  strncpy(c->name, instanceName ? instanceName : "law", sizeof c->name - 1);
  c->name[sizeof c->name - 1] = '\0';
  clear(c);
  return c;
}

void fmi2FreeInstance(fmi2Component c) {
  instance* me = (instance*)c;
  if (me && me->cb && me->cb->freeMemory) me->cb->freeMemory(me);
}

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean toleranceDefined, fmi2Real tolerance,
                               fmi2Real startTime, fmi2Boolean stopTimeDefined, fmi2Real stopTime) {
  (void)toleranceDefined, (void)tolerance, (void)stopTimeDefined, (void)stopTime;
  ((instance*)c)->time = startTime;
  return fmi2OK;
}

fmi2Status fmi2EnterInitializationMode(fmi2Component c) {
  (void)c;
  return fmi2OK;
}

fmi2Status fmi2ExitInitializationMode(fmi2Component c) {
  instance* me = (instance*)c;
  td_real y0[LAW_N], tau0[LAW_N];
  int j;
  for (j = 0; j < LAW_N; ++j) {
    y0[j] = (td_real)me->value[j];
    tau0[j] = (td_real)me->value[4 * LAW_N + j];
  }
  law_reset(&me->law, y0, tau0);
  return fmi2OK;
}

fmi2Status fmi2Terminate(fmi2Component c) {
  (void)c;
  return fmi2OK;
}

fmi2Status fmi2Reset(fmi2Component c) {
  clear((instance*)c);
  return fmi2OK;
}

static fmi2Status bad_reference(instance* c) {
  say(c, fmi2Error, "a value reference that is not one of this FMU's");
  return fmi2Error;
}

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                       fmi2Real value[]) {
  instance* me = (instance*)c;
  size_t i;
  for (i = 0; i < nvr; ++i) {
    if (vr[i] >= N_VARIABLES) return bad_reference(me);
    value[i] = me->value[vr[i]];
  }
  return fmi2OK;
}

fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                       const fmi2Real value[]) {
  instance* me = (instance*)c;
  size_t i;
  for (i = 0; i < nvr; ++i) {
    if (vr[i] >= N_INPUTS * LAW_N) return bad_reference(me); /* the torque is an output */
    me->value[vr[i]] = value[i];
  }
  return fmi2OK;
}

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real t, fmi2Real h, fmi2Boolean noSetPrior) {
  instance* me = (instance*)c;
  td_real in[N_INPUTS][LAW_N], tau[LAW_N];
  int b, j;
  (void)noSetPrior;
  if (fabs(h - (fmi2Real)LAW_PERIOD) > 1e-9 * (fmi2Real)LAW_PERIOD) {
    say(me, fmi2Error, "the step size is not the law's period (DefaultExperiment stepSize)");
    return fmi2Error;
  }
  for (b = 0; b < N_INPUTS; ++b)
    for (j = 0; j < LAW_N; ++j) in[b][j] = (td_real)me->value[b * LAW_N + j];
  if (law_step(&me->law, in[0], in[1], in[2], in[3], in[4], tau) != 0) {
    say(me, fmi2Error, "an input or the torque is not finite: reset the FMU");
    return fmi2Error;
  }
  for (j = 0; j < LAW_N; ++j) me->value[N_INPUTS * LAW_N + j] = (fmi2Real)tau[j];
  me->time = t + h;
  return fmi2OK;
}

/* What a sampled controller does not have: every call says so. */
static fmi2Status unsupported(fmi2Component c, const char* what) {
  if (c) say((instance*)c, fmi2Error, what);
  return fmi2Error;
}

fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                          fmi2Integer v[]) {
  (void)vr, (void)v;
  return n ? unsupported(c, "no Integer variables") : fmi2OK;
}
fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                          fmi2Boolean v[]) {
  (void)vr, (void)v;
  return n ? unsupported(c, "no Boolean variables") : fmi2OK;
}
fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2String v[]) {
  (void)vr, (void)v;
  return n ? unsupported(c, "no String variables") : fmi2OK;
}
fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                          const fmi2Integer v[]) {
  (void)vr, (void)v;
  return n ? unsupported(c, "no Integer variables") : fmi2OK;
}
fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                          const fmi2Boolean v[]) {
  (void)vr, (void)v;
  return n ? unsupported(c, "no Boolean variables") : fmi2OK;
}
fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                         const fmi2String v[]) {
  (void)vr, (void)v;
  return n ? unsupported(c, "no String variables") : fmi2OK;
}
fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate* s) {
  (void)s;
  return unsupported(c, "canGetAndSetFMUstate is false");
}
fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate s) {
  (void)s;
  return unsupported(c, "canGetAndSetFMUstate is false");
}
fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate* s) {
  (void)s;
  return unsupported(c, "canGetAndSetFMUstate is false");
}
fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate s, size_t* size) {
  (void)s, (void)size;
  return unsupported(c, "canSerializeFMUstate is false");
}
fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate s, fmi2Byte b[], size_t size) {
  (void)s, (void)b, (void)size;
  return unsupported(c, "canSerializeFMUstate is false");
}
fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte b[], size_t size,
                                   fmi2FMUstate* s) {
  (void)s, (void)b, (void)size;
  return unsupported(c, "canSerializeFMUstate is false");
}
fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference u[], size_t nu,
                                        const fmi2ValueReference k[], size_t nk,
                                        const fmi2Real dk[], fmi2Real du[]) {
  (void)u, (void)nu, (void)k, (void)nk, (void)dk, (void)du;
  return unsupported(c, "providesDirectionalDerivative is false");
}
fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                       const fmi2Integer order[], const fmi2Real v[]) {
  (void)vr, (void)n, (void)order, (void)v;
  return unsupported(c, "canInterpolateInputs is false");
}
fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                        const fmi2Integer order[], fmi2Real v[]) {
  (void)vr, (void)n, (void)order, (void)v;
  return unsupported(c, "maxOutputDerivativeOrder is 0");
}
fmi2Status fmi2CancelStep(fmi2Component c) { return unsupported(c, "doStep never pends"); }
fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status* v) {
  (void)s, (void)v;
  return unsupported(c, "doStep never pends");
}
fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real* v) {
  if (s == fmi2LastSuccessfulTime) {
    *v = ((instance*)c)->time;
    return fmi2OK;
  }
  return unsupported(c, "doStep never pends");
}
fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s, fmi2Integer* v) {
  (void)s, (void)v;
  return unsupported(c, "doStep never pends");
}
fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s, fmi2Boolean* v) {
  if (s == fmi2Terminated) {
    *v = 0;
    return fmi2OK;
  }
  return unsupported(c, "doStep never pends");
}
fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s, fmi2String* v) {
  (void)s, (void)v;
  return unsupported(c, "doStep never pends");
}
