#!/usr/bin/env python3
"""foot-trace.py - ankle forward position and height over a transition, three motions in one
SVG (docs/RESULTS.md, "Foot contact in generated frames"): the real clip, the transition with
--no-foot-fix and with the foot solve, all as CSV from `mdc convert` / `mdc compose`.

  python3 scripts/foot-trace.py REAL.csv OFF.csv ON.csv GAP_START GAP_END OUT.svg
"""
import sys
def load(f):
    rows=[l for l in open(f) if not l.startswith('#')]
    h=rows[0].strip().split(','); return h,[[float(x) for x in r.split(',')] for r in rows[1:]]
h,real=load(sys.argv[1]); _,off=load(sys.argv[2]); _,on=load(sys.argv[3])
s0,s1=int(sys.argv[4]),int(sys.argv[5]); t0,t1=max(3,s0-14),min(len(real)-1,s1+16)
fl=min(min(r[h.index('r_ankle_y')],r[h.index('l_ankle_y')]) for r in real)
W,H=1200,620; L,R=70,20
panels=[('right ankle, forward position (m)','r_ankle_z',None),('right ankle height above the floor (cm)','r_ankle_y',fl),
        ('left ankle, forward position (m)','l_ankle_z',None),('left ankle height above the floor (cm)','l_ankle_y',fl)]
ph=(H-60)/4
o=['<svg xmlns="http://www.w3.org/2000/svg" width="%d" height="%d" font-family="sans-serif" font-size="12"><rect width="100%%" height="100%%" fill="white"/>'%(W,H)]
o.append('<text x="%d" y="16" font-weight="bold">frames %d-%d generated (shaded): real (grey), network (--no-foot-fix, red), foot solve on (blue)</text>'%(L,s0,s1-1))
X=lambda t: L+(t-t0)/(t1-t0)*(W-L-R)
for k,(title,col,f) in enumerate(panels):
    y0=30+k*ph; top=y0+14; bot=y0+ph-12
    i=h.index(col)
    vals=lambda d:[(d[t][i]-f)*100 if f is not None else d[t][i] for t in range(t0,t1)]
    allv=vals(real)+vals(off)+vals(on); lo,hi=min(allv),max(allv); pad=(hi-lo)*0.05+1e-6; lo-=pad; hi+=pad
    Y=lambda v: bot-(v-lo)/(hi-lo)*(bot-top)
    o.append('<rect x="%.1f" y="%.1f" width="%.1f" height="%.1f" fill="#fde8d0"/>'%(X(s0),top,X(s1)-X(s0),bot-top))
    o.append('<rect x="%d" y="%.1f" width="%d" height="%.1f" fill="none" stroke="#999"/>'%(L,top,W-L-R,bot-top))
    o.append('<text x="%d" y="%.1f">%s</text>'%(L+4,top-2,title))
    if f is not None and lo<0<hi:
        o.append('<line x1="%d" x2="%d" y1="%.1f" y2="%.1f" stroke="#000" stroke-dasharray="4,3"/>'%(L,W-R,Y(0),Y(0)))
    for v in (lo+pad,hi-pad):
        o.append('<text x="%d" y="%.1f" text-anchor="end">%.2f</text>'%(L-4,Y(v)+4,v))
    for d,c,wd in ((real,'#888',3),(off,'#d62728',1.6),(on,'#1f5fbf',1.6)):
        pts=' '.join('%.1f,%.1f'%(X(t),Y(v)) for t,v in zip(range(t0,t1),vals(d)))
        o.append('<polyline fill="none" stroke="%s" stroke-width="%s" points="%s"/>'%(c,wd,pts))
for t in range(t0,t1+1,10):
    o.append('<text x="%.1f" y="%d" text-anchor="middle">%d</text>'%(X(t),H-12,t))
o.append('<text x="%d" y="%d" text-anchor="end">frame (50 Hz)</text>'%(W-R,H-26))
o.append('</svg>')
open(sys.argv[6],'w').write('\n'.join(o))
