import struct,sys
b=open(sys.argv[1],'rb').read()
foot=b[-8-29:-8]
assert foot[0]==0x02
summary_start,=struct.unpack('<Q',foot[9:17])
i=summary_start
while i < len(b)-37:
    op=b[i]; n,=struct.unpack('<Q',b[i+1:i+9]); c=b[i+9:i+9+n]
    if op==0x0B:
        mc,sc,cc,ac,mdc,chc,st,en=struct.unpack('<QHIIIIQQ',c[:42])
        print(st, en, (en-st)/1e9); break
    i+=9+n
