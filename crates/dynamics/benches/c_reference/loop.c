/* The plain C loop behind the integrator's speed target (docs/performance.md, section 1), written for tautline (MIT OR Apache-2.0).
 *
 * The same computation as `dynamics/rk4_delayed_loop_10k` (benches/integrator.rs): classic RK4 on
 * x'' = -c v|v| + g(t) u(t - tau) + d(t) with tabulated g, d; the RTDC-shaped controller
 * lambda = -v + a e + b I - gamma W - u, u' = -gamma u + K lambda, I' = e, e = -x; W' = u - u(t - tau_max);
 * a ring buffer of u and u' read on the nodes and by cubic Hermite at the half steps
 * (tau = 0.5 s, tau_max = 1 s, h = 1 ms, 10,000 steps). Not built by cargo:
 *
 *   gcc -O2 -o /tmp/c_loop crates/dynamics/benches/c_reference/loop.c -lm && /tmp/c_loop
 *
 * prints the best, mean and median ns per step over 2000 runs, and x(10 s) (the mean over the runs;
 * `cargo run -p tautline-dynamics --release --example integrator_loop` prints the Rust value).
 */
#include <stdio.h>
#include <math.h>
#include <stdlib.h>
#include <time.h>
#define N 10000
#define CAP 2048
#define MASK (CAP-1)
static double tab[2*N+1][2];
static double ub[CAP], dub[CAP];
typedef struct { double x, v, I, u, W; } S;
static inline void f(const S*s, double g, double d, double ud, double um, S*ds, double a, double b, double gm, double k, double c){
  double e = -s->x;
  double lam = -s->v + a*e + b*s->I - gm*s->W - s->u;
  ds->x = s->v; ds->v = -c*s->v*fabs(s->v) + g*ud + d;
  ds->I = e; ds->u = -gm*s->u + k*lam; ds->W = s->u - um;
}
static inline double rd(long j, const double*w){ if(j<0) return 0; return w[0]*ub[j&MASK]+w[1]*ub[(j+1)&MASK]+w[2]*dub[j&MASK]+w[3]*dub[(j+1)&MASK]; }
double run(double a,double b,double gm,double k,double c,double h){
  S s={1,0,0,0,0}; long dt=500, dm=1000; // tau = 0.5 = 500 steps, tau_max = 1000 steps
  // half-node reads: weights for theta=0.5
  double wh[4]={0.5,0.5,0.125*h,-0.125*h}; double w0[4]={1,0,0,0};
  for(long n=0;n<N;n++){
    S k1,k2,k3,k4,t;
    double *g=tab[2*n];
    double ud0 = n-dt>=0?ub[(n-dt)&MASK]:0, um0 = n-dm>=0?ub[(n-dm)&MASK]:0;
    ub[n&MASK]=s.u;
    f(&s,g[0],g[1],ud0,um0,&k1,a,b,gm,k,c);
    dub[n&MASK]=k1.u;
    double udm = (n-dt>=0)?rd(n-dt,wh):0, umm=(n-dm>=0)?rd(n-dm,wh):0;
    double ude = n+1-dt>=0?ub[(n+1-dt)&MASK]:0, ume=n+1-dm>=0?ub[(n+1-dm)&MASK]:0;
    double hh=0.5*h;
    t.x=s.x+hh*k1.x;t.v=s.v+hh*k1.v;t.I=s.I+hh*k1.I;t.u=s.u+hh*k1.u;t.W=s.W+hh*k1.W;
    f(&t,tab[2*n+1][0],tab[2*n+1][1],udm,umm,&k2,a,b,gm,k,c);
    t.x=s.x+hh*k2.x;t.v=s.v+hh*k2.v;t.I=s.I+hh*k2.I;t.u=s.u+hh*k2.u;t.W=s.W+hh*k2.W;
    f(&t,tab[2*n+1][0],tab[2*n+1][1],udm,umm,&k3,a,b,gm,k,c);
    t.x=s.x+h*k3.x;t.v=s.v+h*k3.v;t.I=s.I+h*k3.I;t.u=s.u+h*k3.u;t.W=s.W+h*k3.W;
    f(&t,tab[2*n+2][0],tab[2*n+2][1],ude,ume,&k4,a,b,gm,k,c);
    double h6=h/6;
    s.x+=h6*(k1.x+2*(k2.x+k3.x)+k4.x);s.v+=h6*(k1.v+2*(k2.v+k3.v)+k4.v);s.I+=h6*(k1.I+2*(k2.I+k3.I)+k4.I);
    s.u+=h6*(k1.u+2*(k2.u+k3.u)+k4.u);s.W+=h6*(k1.W+2*(k2.W+k3.W)+k4.W);
    if(!(fabs(s.x)+fabs(s.v)+fabs(s.I)+fabs(s.u)+fabs(s.W) < 1e9)) return NAN;
  }
  return s.x;
}
static int cmp(const void*a,const void*b){double x=*(double*)a,y=*(double*)b;return (x>y)-(x<y);}
int main(){
  double h=1e-3;
  for(int k=0;k<=2*N;k++){double t=0.5*h*k; tab[k][0]=1+0.2*sin(5*t); tab[k][1]=7+sin(2*t)+0.5*sin(20*t);}
  double best=1e9, r=0, tot=0; static double arr[2000];
  for(int rep=0;rep<2000;rep++){
    struct timespec a,b; clock_gettime(CLOCK_MONOTONIC,&a);
    r+=run(2,0.5,0.3,8,0.174929,h);
    clock_gettime(CLOCK_MONOTONIC,&b);
    double ns=(b.tv_sec-a.tv_sec)*1e9+(b.tv_nsec-a.tv_nsec);
    if(ns<best)best=ns; tot+=ns; arr[rep]=ns;
  }
  qsort(arr,2000,sizeof(double),cmp); printf("best %.2f mean %.2f median %.2f ns/step (x(10 s) = %.15f m)\n", best/N, tot/2000/N, arr[1000]/N, r/2000);
}
