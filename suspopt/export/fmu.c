/* The FMI 2.0 interface (co-simulation and model exchange) of a suspopt vehicle model,
   written by suspopt.export.fmu. The same file serves every model: the model's sizes,
   names, parameter defaults and ranges are in fmu_config.h, its functions are CasADi's
   generated C in model.c (model.h): fmu_step(x, u, w0, w1, h, p) -> x_next, classical
   RK4 with FMU_SUBSTEPS steps per interval, the road inputs linear in between, the
   control inputs held (co-simulation); fmu_ode(x, u, w, p) -> x' (model exchange);
   fmu_out(x, u, w, p) -> y.

   Value references: [0, NU) the control inputs u, [NU, NU+NW) the road inputs w, then
   the outputs y, the states x, their derivatives and the parameters p, in the model's
   order.

   Behaviour (see suspopt.export.fmu's docstring): a doStep of k * FMU_DT takes k steps
   of FMU_DT; any other step size, a communication point that is not the FMU's time, a
   parameter outside its admissible range, a non-finite value or a non-finite state
   after a step is fmi2Error with a log message. Memory is allocated in fmi2Instantiate
   only, through the environment's allocateMemory. C99, no global state.

   A closed loop (fmu_config.h defines FMU_CLOSED_LOOP and includes loop.h): before each
   step of FMU_DT the controller in loop.c reads its measurements at the state, the
   commands in force and the road at the step's start, and sets the commanded inputs
   (fmu_commanded), which are then outputs; co-simulation only. */

#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <string.h>

#include "fmi2Functions.h"
#include "model.h"
#include "fmu_config.h"

#define VR_U 0
#define VR_W (VR_U + FMU_NU)
#define VR_Y (VR_W + FMU_NW)
#define VR_X (VR_Y + FMU_NY)
#define VR_DX (VR_X + FMU_NX)
#define VR_P (VR_DX + FMU_NX)
#define FMU_NV (VR_P + FMU_NP)
#define FMU_MSG 1024

typedef enum { INSTANTIATED, INITIALIZATION, STEP, TERMINATED, FAILED } Phase;

typedef struct {
    fmi2CallbackFunctions cb;
    char* name;
    Phase phase;
    fmi2Type type;
    fmi2Boolean logging;
    double time;
    /* one spare slot each: no array has size zero (a model without control inputs) */
    double x[FMU_NX + 1], xn[FMU_NX + 1], dx[FMU_NX + 1];
    double u[FMU_NU + 1];
    double w[FMU_NW + 1], wd[FMU_NW + 1], w0[FMU_NW + 1], w1[FMU_NW + 1];
    double y[FMU_NY + 1];
    double p[FMU_NP + 1];
    const casadi_real** arg;
    casadi_real** res;
    casadi_int* iw;
    casadi_real* work;
    char msg[FMU_MSG];
    char out[2 * FMU_MSG];
#ifdef FMU_CLOSED_LOOP
    fmu_loop_t loop;
#endif
} Instance;

/* The message formatted here and passed as the logger's format with every '%' doubled:
   a logger that formats it (as FMI 2.0 asks) and one that prints it as it is both show
   the text. */
static void vsay(Instance* s, fmi2Status status, const char* fmt, va_list ap) {
    size_t i, j = 0;
    if (s->cb.logger == NULL) return;
    vsnprintf(s->msg, sizeof s->msg, fmt, ap);
    for (i = 0; s->msg[i] != '\0' && j + 2 < sizeof s->out; ++i) {
        if (s->msg[i] == '%') s->out[j++] = '%';
        s->out[j++] = s->msg[i];
    }
    s->out[j] = '\0';
    s->cb.logger(s->cb.componentEnvironment, s->name, status,
                 status == fmi2Warning ? "logStatusWarning" : "logStatusError", s->out);
}

static void say(Instance* s, fmi2Status status, const char* fmt, ...) {
    va_list ap;
    va_start(ap, fmt);
    vsay(s, status, fmt, ap);
    va_end(ap);
}

/* Log an error; fmi2Error. */
static fmi2Status err(Instance* s, const char* fmt, ...) {
    va_list ap;
    va_start(ap, fmt);
    vsay(s, fmi2Error, fmt, ap);
    va_end(ap);
    return fmi2Error;
}

static const char* name_of(long vr) {
    return vr >= 0 && vr < FMU_NV ? fmu_names[vr] : "(unknown)";
}

static int usable(Instance* s, const char* fn) {
    if (s == NULL) return 0;
    if (s->phase == FAILED) {
        say(s, fmi2Error, "%s: the instance is in the error state after an earlier error; "
            "reset or free it", fn);
        return 0;
    }
    return 1;
}

static fmi2Status wrong_phase(Instance* s, const char* fn) {
    static const char* const phases[] = {"instantiated", "initialization mode",
                                         "step (or event and continuous-time) mode",
                                         "terminated", "error"};
    say(s, fmi2Error, "%s is not allowed in %s", fn, phases[s->phase]);
    return fmi2Error;
}

static fmi2Status for_type(Instance* s, const char* fn) {
    return err(s, "%s is not a function of this instance's interface (%s)", fn,
               s->type == fmi2CoSimulation ? "co-simulation" : "model exchange");
}

static void defaults(Instance* s) {
    int i;
    for (i = 0; i <= FMU_NX; ++i) s->x[i] = s->xn[i] = s->dx[i] = 0.0;
    for (i = 0; i <= FMU_NU; ++i) s->u[i] = 0.0;
    for (i = 0; i <= FMU_NW; ++i) s->w[i] = s->wd[i] = s->w0[i] = s->w1[i] = 0.0;
    for (i = 0; i <= FMU_NY; ++i) s->y[i] = 0.0;
    for (i = 0; i < FMU_NP; ++i) s->p[i] = fmu_param_start[i];
    s->p[FMU_NP] = 0.0;
    s->time = 0.0;
#ifdef FMU_CLOSED_LOOP
    fmu_loop_reset(&s->loop);
#endif
    s->phase = INSTANTIATED;
}

static void outputs(Instance* s) {
    s->arg[0] = s->x;
    s->arg[1] = s->u;
    s->arg[2] = s->w;
    s->arg[3] = s->p;
    s->res[0] = s->y;
    fmu_out(s->arg, s->res, s->iw, s->work, 0);
}

static void derivatives(Instance* s) {
    s->arg[0] = s->x;
    s->arg[1] = s->u;
    s->arg[2] = s->w;
    s->arg[3] = s->p;
    s->res[0] = s->dx;
    fmu_ode(s->arg, s->res, s->iw, s->work, 0);
}

static casadi_int larger(casadi_int a, casadi_int b, casadi_int c) {
    return a > b ? (a > c ? a : c) : (b > c ? b : c);
}

/* ------------------------------------------------------------------ common functions */
const char* fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }

const char* fmi2GetVersion(void) { return fmi2Version; }

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean loggingOn, size_t nCategories,
                               const fmi2String categories[]) {
    Instance* s = (Instance*)c;
    (void)nCategories;
    (void)categories;
    if (s == NULL) return fmi2Error;
    s->logging = loggingOn;
    return fmi2OK;
}

fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String fmuGUID,
                              fmi2String fmuResourceLocation,
                              const fmi2CallbackFunctions* functions, fmi2Boolean visible,
                              fmi2Boolean loggingOn) {
    Instance* s;
    casadi_int a1, r1, i1, w1, a2, r2, i2, w2, a3, r3, i3, w3;
    size_t len;
    (void)fmuResourceLocation;
    (void)visible;
    if (functions == NULL || functions->allocateMemory == NULL || functions->freeMemory == NULL)
        return NULL;
    s = (Instance*)functions->allocateMemory(1, sizeof(Instance));
    if (s == NULL) return NULL;
    s->cb = *functions;
    s->logging = loggingOn;
    s->name = NULL;
    len = strlen(instanceName != NULL ? instanceName : FMU_ID);
    s->name = (char*)functions->allocateMemory(len + 1, 1);
    fmu_step_work(&a1, &r1, &i1, &w1);
    fmu_out_work(&a2, &r2, &i2, &w2);
    fmu_ode_work(&a3, &r3, &i3, &w3);
    s->arg = (const casadi_real**)functions->allocateMemory((size_t)larger(a1, a2, a3) + 1,
                                                            sizeof(casadi_real*));
    s->res = (casadi_real**)functions->allocateMemory((size_t)larger(r1, r2, r3) + 1,
                                                      sizeof(casadi_real*));
    s->iw = (casadi_int*)functions->allocateMemory((size_t)larger(i1, i2, i3) + 1,
                                                   sizeof(casadi_int));
    s->work = (casadi_real*)functions->allocateMemory((size_t)larger(w1, w2, w3) + 1,
                                                      sizeof(casadi_real));
    if (s->name == NULL || s->arg == NULL || s->res == NULL || s->iw == NULL || s->work == NULL) {
        fmi2FreeInstance(s);
        return NULL;
    }
    memcpy(s->name, instanceName != NULL ? instanceName : FMU_ID, len + 1);
#ifdef FMU_CLOSED_LOOP
    if (fmu_loop_init(&s->loop) != 0) {
        fmi2FreeInstance(s);
        return NULL;
    }
#endif
    defaults(s);
    s->type = fmuType;
    if (fmuType != fmi2CoSimulation && fmuType != fmi2ModelExchange) {
        say(s, fmi2Error, "fmi2Instantiate: fmuType %d is neither fmi2ModelExchange nor "
            "fmi2CoSimulation", (int)fmuType);
        fmi2FreeInstance(s);
        return NULL;
    }
#ifdef FMU_CLOSED_LOOP
    if (fmuType != fmi2CoSimulation) {
        say(s, fmi2Error, "fmi2Instantiate: this FMU is a closed loop with a sampled "
            "controller: co-simulation only");
        fmi2FreeInstance(s);
        return NULL;
    }
#endif
    if (fmuGUID == NULL || strcmp(fmuGUID, FMU_GUID) != 0) {
        say(s, fmi2Error, "fmi2Instantiate: GUID %s does not match this FMU's %s",
            fmuGUID != NULL ? fmuGUID : "(null)", FMU_GUID);
        fmi2FreeInstance(s);
        return NULL;
    }
    return s;
}

void fmi2FreeInstance(fmi2Component c) {
    Instance* s = (Instance*)c;
    fmi2CallbackFreeMemory release;
    if (s == NULL) return;
    release = s->cb.freeMemory;
    if (s->work != NULL) release(s->work);
    if (s->iw != NULL) release(s->iw);
    if (s->res != NULL) release((void*)s->res);
    if (s->arg != NULL) release((void*)s->arg);
    if (s->name != NULL) release(s->name);
    release(s);
}

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean toleranceDefined, fmi2Real tolerance,
                               fmi2Real startTime, fmi2Boolean stopTimeDefined,
                               fmi2Real stopTime) {
    Instance* s = (Instance*)c;
    (void)toleranceDefined;
    (void)tolerance;
    (void)stopTimeDefined;
    (void)stopTime;
    if (!usable(s, "fmi2SetupExperiment")) return fmi2Error;
    if (s->phase != INSTANTIATED) return wrong_phase(s, "fmi2SetupExperiment");
    if (!isfinite(startTime))
        return err(s, "%s: startTime = %.17g is not finite", "fmi2SetupExperiment",
                    startTime);
    s->time = startTime;
    return fmi2OK;
}

fmi2Status fmi2EnterInitializationMode(fmi2Component c) {
    Instance* s = (Instance*)c;
    if (!usable(s, "fmi2EnterInitializationMode")) return fmi2Error;
    if (s->phase != INSTANTIATED) return wrong_phase(s, "fmi2EnterInitializationMode");
    s->phase = INITIALIZATION;
    return fmi2OK;
}

fmi2Status fmi2ExitInitializationMode(fmi2Component c) {
    Instance* s = (Instance*)c;
    if (!usable(s, "fmi2ExitInitializationMode")) return fmi2Error;
    if (s->phase != INITIALIZATION) return wrong_phase(s, "fmi2ExitInitializationMode");
    s->phase = STEP;
    return fmi2OK;
}

fmi2Status fmi2Terminate(fmi2Component c) {
    Instance* s = (Instance*)c;
    if (!usable(s, "fmi2Terminate")) return fmi2Error;
    if (s->phase != STEP) return wrong_phase(s, "fmi2Terminate");
    s->phase = TERMINATED;
    return fmi2OK;
}

fmi2Status fmi2Reset(fmi2Component c) {
    Instance* s = (Instance*)c;
    if (s == NULL) return fmi2Error;
    defaults(s);
    return fmi2OK;
}

/* ------------------------------------------------------------------ values */
fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                       fmi2Real value[]) {
    Instance* s = (Instance*)c;
    size_t i;
    int computed = 0, rates = 0;
    if (s == NULL) return fmi2Error; /* also in the error state: the last finite state */
    if (nvr > 0 && (vr == NULL || value == NULL))
        return err(s, "%s: vr or value is NULL", "fmi2GetReal");
    for (i = 0; i < nvr; ++i)
        if ((long)vr[i] >= FMU_NV)
            return err(s, "fmi2GetReal: no variable has value reference %u (there are %d)",
                       (unsigned)vr[i], FMU_NV);
    for (i = 0; i < nvr; ++i) {
        long r = (long)vr[i];
        if (r < VR_W) value[i] = s->u[r - VR_U];
        else if (r < VR_Y) value[i] = s->w[r - VR_W];
        else if (r < VR_X) {
            if (!computed) outputs(s);
            computed = 1;
            value[i] = s->y[r - VR_Y];
        } else if (r < VR_DX) value[i] = s->x[r - VR_X];
        else if (r < VR_P) {
            if (!rates) derivatives(s);
            rates = 1;
            value[i] = s->dx[r - VR_DX];
        } else value[i] = s->p[r - VR_P];
    }
    return fmi2OK;
}

/* Checks every value first: a call that fails changes nothing. */
fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                       const fmi2Real value[]) {
    Instance* s = (Instance*)c;
    size_t i;
    if (!usable(s, "fmi2SetReal")) return fmi2Error;
    if (nvr > 0 && (vr == NULL || value == NULL))
        return err(s, "%s: vr or value is NULL", "fmi2SetReal");
    if (s->phase == TERMINATED) return wrong_phase(s, "fmi2SetReal");
    for (i = 0; i < nvr; ++i) {
        long r = (long)vr[i];
        double v = value[i];
        if (r >= FMU_NV)
            return err(s, "fmi2SetReal: no variable has value reference %u (there are %d)",
                       (unsigned)r, FMU_NV);
        if (r >= VR_Y && r < VR_X)
            return err(s, "fmi2SetReal: %s is an output and cannot be set",
                        name_of(r));
        if (r < VR_W && fmu_commanded[r - VR_U])
            return err(s, "fmi2SetReal: %s is set by the controller in the loop (an output) "
                       "and cannot be set", name_of(r));
        if (r >= VR_DX && r < VR_P)
            return err(s, "fmi2SetReal: %s is a state derivative and cannot be set",
                       name_of(r));
        if (r >= VR_X && r < VR_DX && s->phase == STEP)
            return err(s, "fmi2SetReal: the state %s can be set only before "
                        "fmi2ExitInitializationMode (it is the initial state)",
                        name_of(r));
        if (r >= VR_P) {
            int k = (int)(r - VR_P);
            int ok = isfinite(v) && (fmu_param_strict[k] ? v > fmu_param_lower[k]
                                                         : v >= fmu_param_lower[k]);
            if (!ok) {
                say(s, fmi2Error, "fmi2SetReal: parameter %s = %.17g is outside its admissible "
                    "range: %s; it keeps %.17g", name_of(r), v, fmu_param_rule[k], s->p[k]);
                return fmi2Error;
            }
        } else if (!isfinite(v))
            return err(s, "fmi2SetReal: %s = %.17g is not finite", name_of(r), v);
    }
    for (i = 0; i < nvr; ++i) {
        long r = (long)vr[i];
        if (r < VR_W) s->u[r - VR_U] = value[i];
        else if (r < VR_Y) {
            s->w[r - VR_W] = value[i];
            s->wd[r - VR_W] = 0.0; /* a new value: held until a derivative is set */
        } else if (r < VR_DX) s->x[r - VR_X] = value[i];
        else s->p[r - VR_P] = value[i];
    }
    return fmi2OK;
}

static fmi2Status none_of_type(Instance* s, const char* fn, size_t nvr) {
    if (s == NULL) return fmi2Error;
    if (nvr == 0) return fmi2OK;
    say(s, fmi2Error, "%s: this FMU has only Real variables", fn);
    return fmi2Error;
}

fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                          fmi2Integer value[]) {
    (void)vr;
    (void)value;
    return none_of_type((Instance*)c, "fmi2GetInteger", nvr);
}

fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                          fmi2Boolean value[]) {
    (void)vr;
    (void)value;
    return none_of_type((Instance*)c, "fmi2GetBoolean", nvr);
}

fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                         fmi2String value[]) {
    (void)vr;
    (void)value;
    return none_of_type((Instance*)c, "fmi2GetString", nvr);
}

fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                          const fmi2Integer value[]) {
    (void)vr;
    (void)value;
    return none_of_type((Instance*)c, "fmi2SetInteger", nvr);
}

fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                          const fmi2Boolean value[]) {
    (void)vr;
    (void)value;
    return none_of_type((Instance*)c, "fmi2SetBoolean", nvr);
}

fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                         const fmi2String value[]) {
    (void)vr;
    (void)value;
    return none_of_type((Instance*)c, "fmi2SetString", nvr);
}

/* ------------------------------------------------------------------ not provided */
static fmi2Status not_provided(fmi2Component c, const char* fn) {
    Instance* s = (Instance*)c;
    if (s == NULL) return fmi2Error;
    say(s, fmi2Error, "%s is not provided by this FMU (see its modelDescription.xml)", fn);
    return fmi2Error;
}

fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate* FMUstate) {
    (void)FMUstate;
    return not_provided(c, "fmi2GetFMUstate");
}

fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate FMUstate) {
    (void)FMUstate;
    return not_provided(c, "fmi2SetFMUstate");
}

fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate* FMUstate) {
    (void)FMUstate;
    return not_provided(c, "fmi2FreeFMUstate");
}

fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate FMUstate, size_t* size) {
    (void)FMUstate;
    (void)size;
    return not_provided(c, "fmi2SerializedFMUstateSize");
}

fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate FMUstate, fmi2Byte serializedState[],
                                 size_t size) {
    (void)FMUstate;
    (void)serializedState;
    (void)size;
    return not_provided(c, "fmi2SerializeFMUstate");
}

fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte serializedState[], size_t size,
                                   fmi2FMUstate* FMUstate) {
    (void)serializedState;
    (void)size;
    (void)FMUstate;
    return not_provided(c, "fmi2DeSerializeFMUstate");
}

fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference vUnknown_ref[],
                                        size_t nUnknown, const fmi2ValueReference vKnown_ref[],
                                        size_t nKnown, const fmi2Real dvKnown[],
                                        fmi2Real dvUnknown[]) {
    (void)vUnknown_ref;
    (void)nUnknown;
    (void)vKnown_ref;
    (void)nKnown;
    (void)dvKnown;
    (void)dvUnknown;
    return not_provided(c, "fmi2GetDirectionalDerivative");
}

fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                        const fmi2Integer order[], fmi2Real value[]) {
    (void)vr;
    (void)nvr;
    (void)order;
    (void)value;
    return not_provided(c, "fmi2GetRealOutputDerivatives (maxOutputDerivativeOrder is 0)");
}

fmi2Status fmi2CancelStep(fmi2Component c) {
    return not_provided(c, "fmi2CancelStep (doStep always completes)");
}

/* ------------------------------------------------------------------ co-simulation */
/* Road inputs: the first derivative makes the input linear over the next step (what
   suspopt.simulate assumes between samples); a new value set by fmi2SetReal resets it
   to zero (held). Control inputs are held over each step: a zero derivative is accepted,
   any other is ignored with fmi2Warning. */
fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[],
                                       size_t nvr, const fmi2Integer order[],
                                       const fmi2Real value[]) {
    Instance* s = (Instance*)c;
    size_t i;
    fmi2Status status = fmi2OK;
    if (!usable(s, "fmi2SetRealInputDerivatives")) return fmi2Error;
    if (s->type != fmi2CoSimulation) return for_type(s, "fmi2SetRealInputDerivatives");
    if (nvr > 0 && (vr == NULL || order == NULL || value == NULL))
        return err(s, "%s: vr, order or value is NULL", "fmi2SetRealInputDerivatives");
    if (s->phase != INITIALIZATION && s->phase != STEP)
        return wrong_phase(s, "fmi2SetRealInputDerivatives");
    for (i = 0; i < nvr; ++i) {
        long r = (long)vr[i];
        if (r >= VR_Y)
            return err(s, "fmi2SetRealInputDerivatives: %s is not an input",
                        name_of(r));
        if (order[i] != 1)
            return err(s, "fmi2SetRealInputDerivatives: order %d for %s; only the first "
                       "derivative (order 1) is used", (int)order[i], name_of(r));
        if (!isfinite(value[i]))
            return err(s, "fmi2SetRealInputDerivatives: the derivative of %s = %.17g is not "
                        "finite", name_of(r), value[i]);
    }
    for (i = 0; i < nvr; ++i) {
        long r = (long)vr[i];
        if (r >= VR_W) s->wd[r - VR_W] = value[i];
        else if (value[i] != 0.0) {
            say(s, fmi2Warning, "fmi2SetRealInputDerivatives: the control input %s is held "
                "over each step (zero-order hold); its derivative %.17g is ignored",
                name_of(r), value[i]);
            status = fmi2Warning;
        }
    }
    return status;
}

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real currentCommunicationPoint,
                      fmi2Real communicationStepSize, fmi2Boolean noSetFMUStatePriorToCurrentPoint) {
    Instance* s = (Instance*)c;
    double ratio, k_real;
    long long k, j;
    int i;
    (void)noSetFMUStatePriorToCurrentPoint;
    if (!usable(s, "fmi2DoStep")) return fmi2Error;
    if (s->type != fmi2CoSimulation) return for_type(s, "fmi2DoStep");
    if (s->phase != STEP) return wrong_phase(s, "fmi2DoStep");
    ratio = communicationStepSize / FMU_DT;
    k_real = floor(ratio + 0.5);
    if (!isfinite(ratio) || k_real < 1.0 || fabs(ratio - k_real) > 1e-6 || k_real > 1e15) {
        say(s, fmi2Error, "fmi2DoStep: communicationStepSize = %.17g s is not a whole multiple "
            "of the FMU's step %.17g s (DefaultExperiment stepSize, fixed at export)",
            communicationStepSize, FMU_DT);
        return fmi2Error;
    }
    if (!isfinite(currentCommunicationPoint) ||
        fabs(currentCommunicationPoint - s->time) > 1e-6 * FMU_DT) {
        say(s, fmi2Error, "fmi2DoStep: currentCommunicationPoint = %.17g s is not the FMU's "
            "time %.17g s", currentCommunicationPoint, s->time);
        return fmi2Error;
    }
    k = (long long)k_real;
    for (j = 0; j < k; ++j) {
        for (i = 0; i < FMU_NW; ++i) {
            s->w0[i] = s->w[i] + s->wd[i] * ((double)j * FMU_DT);
            s->w1[i] = s->w[i] + s->wd[i] * ((double)(j + 1) * FMU_DT);
        }
#ifdef FMU_CLOSED_LOOP
        if (fmu_loop_command(&s->loop, s->x, s->u, s->w0, s->p) < 0)
            say(s, fmi2Warning, "fmi2DoStep: at t = %.17g s the controller read a non-finite "
                "input or failed, and gave its safe commands (each damper at the soft end)",
                s->time + (double)j * FMU_DT);
#endif
        {
            const double h = FMU_DT;
            s->arg[0] = s->x;
            s->arg[1] = s->u;
            s->arg[2] = s->w0;
            s->arg[3] = s->w1;
            s->arg[4] = &h;
            s->arg[5] = s->p;
            s->res[0] = s->xn;
            fmu_step(s->arg, s->res, s->iw, s->work, 0);
        }
        for (i = 0; i < FMU_NX; ++i) {
            if (!isfinite(s->xn[i])) {
                say(s, fmi2Error, "fmi2DoStep: the state %s became non-finite (%g) in the step "
                    "from t = %.17g s; the step %.17g s is too long for the parameters or the "
                    "inputs are extreme; the FMU keeps the state at t = %.17g s and must be "
                    "reset", fmu_names[VR_X + i], s->xn[i],
                    s->time + (double)j * FMU_DT, FMU_DT, s->time + (double)j * FMU_DT);
                s->phase = FAILED;
                return fmi2Error;
            }
        }
        for (i = 0; i < FMU_NX; ++i) s->x[i] = s->xn[i];
    }
    for (i = 0; i < FMU_NW; ++i) s->w[i] = s->w1[i];
    s->time = currentCommunicationPoint + communicationStepSize;
    return fmi2OK;
}

fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind kind, fmi2Status* value) {
    (void)kind;
    (void)value;
    return not_provided(c, "fmi2GetStatus (doStep is synchronous)");
}

fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind kind, fmi2Real* value) {
    Instance* s = (Instance*)c;
    if (s == NULL || value == NULL) return fmi2Error;
    if (kind != fmi2LastSuccessfulTime)
        return not_provided(c, "fmi2GetRealStatus (other than fmi2LastSuccessfulTime)");
    *value = s->time;
    return fmi2OK;
}

fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind kind, fmi2Integer* value) {
    (void)kind;
    (void)value;
    return not_provided(c, "fmi2GetIntegerStatus");
}

fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind kind, fmi2Boolean* value) {
    (void)kind;
    (void)value;
    return not_provided(c, "fmi2GetBooleanStatus");
}

fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind kind, fmi2String* value) {
    (void)kind;
    (void)value;
    return not_provided(c, "fmi2GetStringStatus");
}

/* ------------------------------------------------------------------ model exchange */
/* The model's own right-hand side (fmu_ode) at the state, inputs and parameters last set;
   no events, no event indicators, every state of nominal size 1. */
static int me_usable(Instance* s, const char* fn) {
    if (!usable(s, fn)) return 0;
    if (s->type != fmi2ModelExchange) {
        for_type(s, fn);
        return 0;
    }
    return 1;
}

static int running(Instance* s, const char* fn) {
    if (s->phase == STEP) return 1;
    wrong_phase(s, fn);
    return 0;
}

static int sized(Instance* s, const char* fn, size_t n, size_t expected) {
    if (n == expected) return 1;
    say(s, fmi2Error, "%s: %lu values asked for; the model has %lu", fn, (unsigned long)n,
        (unsigned long)expected);
    return 0;
}

fmi2Status fmi2EnterEventMode(fmi2Component c) {
    Instance* s = (Instance*)c;
    if (!me_usable(s, "fmi2EnterEventMode") || !running(s, "fmi2EnterEventMode"))
        return fmi2Error;
    return fmi2OK;
}

fmi2Status fmi2NewDiscreteStates(fmi2Component c, fmi2EventInfo* eventInfo) {
    Instance* s = (Instance*)c;
    if (!me_usable(s, "fmi2NewDiscreteStates") || !running(s, "fmi2NewDiscreteStates"))
        return fmi2Error;
    if (eventInfo == NULL) return err(s, "fmi2NewDiscreteStates: eventInfo is NULL");
    eventInfo->newDiscreteStatesNeeded = fmi2False;
    eventInfo->terminateSimulation = fmi2False;
    eventInfo->nominalsOfContinuousStatesChanged = fmi2False;
    eventInfo->valuesOfContinuousStatesChanged = fmi2False;
    eventInfo->nextEventTimeDefined = fmi2False;
    eventInfo->nextEventTime = 0.0;
    return fmi2OK;
}

fmi2Status fmi2EnterContinuousTimeMode(fmi2Component c) {
    Instance* s = (Instance*)c;
    if (!me_usable(s, "fmi2EnterContinuousTimeMode") ||
        !running(s, "fmi2EnterContinuousTimeMode"))
        return fmi2Error;
    return fmi2OK;
}

fmi2Status fmi2CompletedIntegratorStep(fmi2Component c,
                                       fmi2Boolean noSetFMUStatePriorToCurrentPoint,
                                       fmi2Boolean* enterEventMode,
                                       fmi2Boolean* terminateSimulation) {
    Instance* s = (Instance*)c;
    (void)noSetFMUStatePriorToCurrentPoint;
    if (!me_usable(s, "fmi2CompletedIntegratorStep") ||
        !running(s, "fmi2CompletedIntegratorStep"))
        return fmi2Error;
    if (enterEventMode == NULL || terminateSimulation == NULL)
        return err(s, "fmi2CompletedIntegratorStep: a result pointer is NULL");
    *enterEventMode = fmi2False;
    *terminateSimulation = fmi2False;
    return fmi2OK;
}

fmi2Status fmi2SetTime(fmi2Component c, fmi2Real time) {
    Instance* s = (Instance*)c;
    if (!me_usable(s, "fmi2SetTime")) return fmi2Error;
    if (!isfinite(time)) return err(s, "fmi2SetTime: time = %.17g is not finite", time);
    s->time = time;
    return fmi2OK;
}

fmi2Status fmi2SetContinuousStates(fmi2Component c, const fmi2Real x[], size_t nx) {
    Instance* s = (Instance*)c;
    size_t i;
    if (!me_usable(s, "fmi2SetContinuousStates")) return fmi2Error;
    if (s->phase != INITIALIZATION && s->phase != STEP)
        return wrong_phase(s, "fmi2SetContinuousStates");
    if (!sized(s, "fmi2SetContinuousStates", nx, FMU_NX)) return fmi2Error;
    if (nx > 0 && x == NULL) return err(s, "fmi2SetContinuousStates: x is NULL");
    for (i = 0; i < nx; ++i)
        if (!isfinite(x[i]))
            return err(s, "fmi2SetContinuousStates: the state %s = %.17g is not finite",
                       fmu_names[VR_X + i], x[i]);
    for (i = 0; i < nx; ++i) s->x[i] = x[i];
    return fmi2OK;
}

fmi2Status fmi2GetContinuousStates(fmi2Component c, fmi2Real x[], size_t nx) {
    Instance* s = (Instance*)c;
    size_t i;
    if (!me_usable(s, "fmi2GetContinuousStates")) return fmi2Error;
    if (!sized(s, "fmi2GetContinuousStates", nx, FMU_NX)) return fmi2Error;
    if (nx > 0 && x == NULL) return err(s, "fmi2GetContinuousStates: x is NULL");
    for (i = 0; i < nx; ++i) x[i] = s->x[i];
    return fmi2OK;
}

fmi2Status fmi2GetDerivatives(fmi2Component c, fmi2Real derivatives_[], size_t nx) {
    Instance* s = (Instance*)c;
    size_t i;
    if (!me_usable(s, "fmi2GetDerivatives")) return fmi2Error;
    if (!sized(s, "fmi2GetDerivatives", nx, FMU_NX)) return fmi2Error;
    if (nx > 0 && derivatives_ == NULL) return err(s, "fmi2GetDerivatives: derivatives is NULL");
    derivatives(s);
    for (i = 0; i < nx; ++i) {
        if (!isfinite(s->dx[i]))
            return err(s, "fmi2GetDerivatives: the derivative of %s is not finite (%g) at "
                       "t = %.17g s", fmu_names[VR_X + i], s->dx[i], s->time);
        derivatives_[i] = s->dx[i];
    }
    return fmi2OK;
}

fmi2Status fmi2GetEventIndicators(fmi2Component c, fmi2Real eventIndicators[], size_t ni) {
    Instance* s = (Instance*)c;
    (void)eventIndicators;
    if (!me_usable(s, "fmi2GetEventIndicators")) return fmi2Error;
    return sized(s, "fmi2GetEventIndicators", ni, 0) ? fmi2OK : fmi2Error;
}

fmi2Status fmi2GetNominalsOfContinuousStates(fmi2Component c, fmi2Real x_nominal[], size_t nx) {
    Instance* s = (Instance*)c;
    size_t i;
    if (!me_usable(s, "fmi2GetNominalsOfContinuousStates")) return fmi2Error;
    if (!sized(s, "fmi2GetNominalsOfContinuousStates", nx, FMU_NX)) return fmi2Error;
    if (nx > 0 && x_nominal == NULL)
        return err(s, "fmi2GetNominalsOfContinuousStates: x_nominal is NULL");
    for (i = 0; i < nx; ++i) x_nominal[i] = 1.0;
    return fmi2OK;
}
